"""``relopush --help``: every command and flag explained, and the text printed as written."""

import argparse

from scripts.cli import build_parser


def _parsers(parser: argparse.ArgumentParser, name: str = "relopush") -> list[tuple[str, argparse.ArgumentParser]]:
    found = [(name, parser)]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                found += _parsers(sub, f"{name} {sub_name}")
    return found


def test_every_flag_of_every_command_has_a_help_text():
    parsers = _parsers(build_parser())
    assert len(parsers) > 20
    missing = [
        f"{name} {action.option_strings or action.dest}"
        for name, parser in parsers
        for action in parser._actions
        if not action.help and not isinstance(action, argparse._SubParsersAction)
    ]
    assert missing == []


def test_no_help_text_shows_an_escaped_percent_sign():
    # Descriptions are printed as written, flag help is %-formatted: "%%" belongs only in the latter.
    shown = {name: parser.format_help() for name, parser in _parsers(build_parser())}
    assert [name for name, text in shown.items() if "%%" in text] == []
