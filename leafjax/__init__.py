"""leafjax: meta-learning to imitate flawed demonstrations (LeaF) in JAX + MJX."""
