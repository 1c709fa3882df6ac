"""leafjax: meta-learning to imitate flawed demonstrations (LeaF) in JAX + MJX."""


def register_family(name, family, description=""):
    """:func:`tasks.registry.register_family`, imported when called, so that ``import leafjax`` stays light."""
    from tasks.registry import register_family as register

    register(name, family, description)
