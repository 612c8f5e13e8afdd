"""The ``swarm`` command's argument parser: errors in one line (light to import: the command
parses its arguments before it loads the models)."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

__all__ = ['OneLineParser']


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2 (no usage
    block), as every other bad input of the project."""

    def error(self, message: str) -> NoReturn:
        print(f'{self.prog}: error: {message}', file=sys.stderr)
        raise SystemExit(2)
