"""The paper's tables and figures, one ``python -m experiments.<name>`` each.

Started that way, the process uses JAX's persistent compilation cache (:mod:`leafjax.compile_cache`),
as train.py and eval.py do; imported by anything else (a benchmark timing a cold start, the tests),
it changes nothing.
"""

from leafjax import compile_cache

if compile_cache.started_as_module(__name__):
    compile_cache.enable()
