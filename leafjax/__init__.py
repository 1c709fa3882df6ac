"""leafjax: meta-learning to imitate flawed demonstrations (LeaF) in JAX + MJX.

The Python API (docs/api.md): ``preset``, ``train``, ``load``, ``load_demos``, ``evaluate``, and the
types ``Config``, ``Demos``, ``DemoFold``, ``Procedure``, ``Policy``.  They are imported on first use,
so ``import leafjax`` (and every submodule import) stays cheap.
"""

API = ("preset", "train", "load", "load_demos", "Config", "Demos", "DemoFold", "Procedure", "Policy")
__all__ = [*API, "evaluate", "register_family"]


def __getattr__(name: str):
    if name in API:
        from leafjax import api

        return getattr(api, name)
    if name == "evaluate":  # the submodule, which is callable as the API's evaluate (its end says why)
        import importlib

        return importlib.import_module("leafjax.evaluate")
    raise AttributeError(f"module 'leafjax' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


def register_family(name, family, description=""):
    """:func:`tasks.registry.register_family`, imported when called, so that ``import leafjax`` stays light."""
    from tasks.registry import register_family as register

    register(name, family, description)
