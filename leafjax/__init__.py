"""leafjax: meta-learning to imitate flawed demonstrations (LeaF) in JAX + MJX.

The Python API (docs/api.md): ``preset``, ``train``, ``load``, ``load_demos``, ``evaluate``,
``register_family``, and the types ``Config``, ``Demos``, ``DemoFold``, ``Procedure``, ``Policy``.  They
are imported on first use, so ``import leafjax`` (and every submodule import) stays cheap.
"""

import importlib

API = ("preset", "train", "load", "load_demos", "Config", "Demos", "DemoFold", "Procedure", "Policy")
__all__ = [*API, "evaluate", "register_family"]
# attribute -> the module that holds it; ``evaluate`` is the submodule itself, which is callable as the
# API's evaluate (leafjax/evaluate.py's end says why)
_HOME = {**dict.fromkeys(API, "leafjax.api"), "evaluate": "leafjax.evaluate", "register_family": "tasks.registry"}


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module 'leafjax' has no attribute {name!r}")
    module = importlib.import_module(_HOME[name])  # on first use (PEP 562): ``import leafjax`` imports nothing
    return module if name == "evaluate" else getattr(module, name)


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
