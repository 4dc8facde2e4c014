"""YAML reading shared by the config files, the command lines and the map files."""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["parse_yaml"]


class _YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e-4`` as a number as YAML 1.2 (and yaml-cpp) do.

    PyYAML follows YAML 1.1, whose floats need a dot: ``1e-4`` would be the string
    ``'1e-4'``, the usual way of writing a learning rate.
    """


_YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def parse_yaml(text: Any) -> Any:
    """``yaml.safe_load`` of a string or stream, with ``1e-4`` read as a number."""
    return yaml.load(text, Loader=_YamlLoader)  # noqa: S506 (a SafeLoader subclass)
