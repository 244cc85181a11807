"""Configuration files (YAML) of relopush, shipped as package data; see relopush_env.config."""
