"""Thin command-line shells: ``relopush <command>`` parses flags and calls library functions."""
