"""Evaluate a run on held-out demos: ``python eval.py DIR [--fold K] [--episodes N] ...``.

The program is :mod:`leafjax.cli_eval`, installed as the ``leafjax-eval`` command; its last stdout line
is one JSON object (DESIGN §6).
"""

from leafjax.cli_eval import main

__all__ = ["main"]  # what the tests and experiments call: main(argv) -> exit status

if __name__ == "__main__":
    from leafjax.cli_eval import entry

    entry()
