"""The settings a user can change stay few, each said in one line: the fields of Config, DataConfig and
every family's default config (``default_config()``), read from the source with ``ast``."""

import ast
import inspect
import textwrap

from leafjax.config import Config, DataConfig
from tasks.registry import FAMILIES, constructor

MAX_FIELDS = 35  # issue #61: what presets, tests or documented commands set; the rest are module constants


def config_classes() -> list[type]:
    families = {type(cls.default_config()) for cls in map(constructor, FAMILIES) if hasattr(cls, "default_config")}
    return [Config, DataConfig, *sorted(families, key=lambda c: c.__name__)]


def fields_and_docstrings(cls: type) -> list[tuple[str, str | None]]:
    """Each annotated field of the class body, with the string literal right after it (None if there is none)."""
    (node,) = ast.parse(textwrap.dedent(inspect.getsource(cls))).body
    body = node.body
    out = []
    for i, stmt in enumerate(body):
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            after = body[i + 1] if i + 1 < len(body) else None
            doc = (after.value.value if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                   and isinstance(after.value.value, str) else None)
            out.append((stmt.target.id, doc))
    return out


def test_the_config_fields_number_at_most_35_in_all():
    classes = config_classes()
    assert len(classes) >= 3, classes  # the gripper families' config was found
    counts = {cls.__name__: len(fields_and_docstrings(cls)) for cls in classes}
    assert all(counts.values()), counts  # the source was read
    assert sum(counts.values()) <= MAX_FIELDS, counts


def test_every_config_field_has_a_one_line_docstring():
    for cls in config_classes():
        for name, doc in fields_and_docstrings(cls):
            assert doc and doc.strip(), f"{cls.__name__}.{name} has no docstring"
            assert "\n" not in doc.strip(), f"{cls.__name__}.{name}: its docstring is more than one line"
