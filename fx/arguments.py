"""argparse types shared by the commands: a value that does not parse is named with what to write
instead, in argparse's one error line ("argument --frames: '1e9' is not a whole number; ...")."""

import argparse


def whole(text: str) -> int:
    """A whole number, e.g. --frames 120 (its range is each command's to check)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; write one such as 120") from None


def number(text: str) -> float:
    """A number, e.g. --fps 29.97 (its range is each command's to check)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; write one such as 30 or 29.97") from None
