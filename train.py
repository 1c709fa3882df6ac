"""Meta-train a method: ``python train.py --preset NAME --run-dir DIR [overrides]``.

The program is :mod:`leafjax.cli_train`, installed as the ``leafjax-train`` command.
"""

from leafjax.cli_train import main

__all__ = ["main"]  # what the tests and experiments call: main(argv) -> exit status

if __name__ == "__main__":
    from leafjax.cli_train import entry

    entry()
