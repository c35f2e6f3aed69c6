"""The YAML dialect of the bench's input files: PyYAML's safe loader with YAML 1.2 numbers and no duplicate keys.

PyYAML implements YAML 1.1, whose number rules differ from what users (and YAML 1.2, JSON, Python) write:
an exponent without a dot (``1e308``, ``1e-3``) or without a sign (``1.0e3``) is read as a *string*, and an
integer with a leading zero (``010``) as octal. ``BenchYamlLoader`` resolves plain scalars by YAML 1.2's
core schema instead: floats ``[-+]? (.digits | digits[.digits]) ([eE][-+]?digits)?``, ``.inf``, ``.nan``;
integers decimal, ``0o`` octal and ``0x`` hex. Everything else (strings, ``true/false``, null, anchors)
is PyYAML's safe loading, unchanged. A mapping that names a key twice is an error (YAML says keys are
unique; PyYAML silently keeps the last value).

Why not a YAML 1.2 library (ruamel.yaml): one more dependency in every node process for the one
difference that bites in a configuration (numbers); PyYAML is already everywhere python-can and cantools
are; and the bench's error messages are built on PyYAML's marks. The subclass changes two resolvers, one
constructor and the mapping check; PyYAML's own loader is left as it is for every other caller.

Speed: the same rules run on libyaml's parser where PyYAML was built with it (``BenchYamlCLoader``, on
``yaml.CSafeLoader``: the resolvers and constructors above are Python either way, libyaml only scans and
parses), ~8x faster (the default config 9.8 -> 1.1 ms). Where it fails in any way, ``load`` reads the input
again with ``BenchYamlLoader`` and that answer stands, so every error (message, marks, snippet) is PyYAML's
own as before; a stream that cannot be read twice is read by ``BenchYamlLoader`` alone.
"""
from __future__ import annotations

import re

import yaml

INT_TAG = "tag:yaml.org,2002:int"
FLOAT_TAG = "tag:yaml.org,2002:float"
MERGE_TAG = "tag:yaml.org,2002:merge"

# YAML 1.2 core schema (https://yaml.org/spec/1.2.2/#1032-tag-resolution); integers first, so a float
# needs a dot or an exponent (the schema resolves "1" as an int before trying floats)
YAML12_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
YAML12_FLOAT = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+\.[0-9]*)(?:[eE][-+]?[0-9]+)?"
                          r"|[-+]?[0-9]+[eE][-+]?[0-9]+"
                          r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")
NUMBER_FIRST_CHARS = list("-+0123456789.")


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping names the same key twice; ``problem_mark`` is the second occurrence."""


class BenchRules(yaml.constructor.SafeConstructor):
    """The bench's construction rules over PyYAML's safe constructor: duplicate keys refused, YAML 1.2 ints
    (with its number resolvers, ``_use_yaml12_numbers``, the rules of both loaders below)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == MERGE_TAG:  # "<<: *anchor": merged keys may be overridden, by YAML's rules
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:  # an unhashable key: PyYAML's own construction reports it
                    continue
                if duplicate:
                    raise DuplicateKeyError("while constructing a mapping", node.start_mark,
                                            f"duplicate key {key!r}", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)

    def construct_yaml12_int(self, node) -> int:
        text = self.construct_scalar(node)
        if text.startswith("0o"):
            return int(text[2:], 8)
        if text.startswith("0x"):
            return int(text[2:], 16)
        return int(text, 10)


def _use_yaml12_numbers(cls) -> None:
    # PyYAML copies the class-level resolver table into the subclass on the first add_implicit_resolver
    cls.add_implicit_resolver(FLOAT_TAG, YAML12_FLOAT, NUMBER_FIRST_CHARS)
    for resolvers in cls.yaml_implicit_resolvers.values():
        resolvers[:] = [(tag, regexp) for tag, regexp in resolvers
                        if tag not in (INT_TAG, FLOAT_TAG) or regexp in (YAML12_INT, YAML12_FLOAT)]
    cls.add_implicit_resolver(INT_TAG, YAML12_INT, NUMBER_FIRST_CHARS)
    cls.add_constructor(INT_TAG, cls.construct_yaml12_int)


class BenchYamlLoader(BenchRules, yaml.SafeLoader):
    """PyYAML's ``SafeLoader`` with YAML 1.2 core-schema numbers and duplicate keys refused."""


# libyaml's parser under the same rules; None where PyYAML was built without libyaml
BenchYamlCLoader = type("BenchYamlCLoader", (BenchRules, yaml.CSafeLoader), {}) if yaml.__with_libyaml__ else None

_use_yaml12_numbers(BenchYamlLoader)
if BenchYamlCLoader is not None:
    _use_yaml12_numbers(BenchYamlCLoader)


def load(stream):
    """The document in ``stream`` (text or a file) by the rules of ``BenchYamlLoader``: parsed by libyaml where
    it can be, else (and on any failure, read again from where it started) by ``BenchYamlLoader`` itself."""
    start = stream.tell() if hasattr(stream, "read") and getattr(stream, "seekable", lambda: False)() else None
    if BenchYamlCLoader is None or (hasattr(stream, "read") and start is None):
        return yaml.load(stream, Loader=BenchYamlLoader)  # noqa: S506  # a SafeLoader subclass
    try:
        return yaml.load(stream, Loader=BenchYamlCLoader)  # noqa: S506  # a CSafeLoader subclass
    except Exception:  # PyYAML's own loader decides, and raises its own error (the C one's marks have no snippet)
        if start is not None:
            stream.seek(start)
        return yaml.load(stream, Loader=BenchYamlLoader)  # noqa: S506
