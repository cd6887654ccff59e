"""Output-path templates of a job file: literal text and plain ``{field}`` or ``{field:spec}``.

The template language is a small, bounded subset of Python's ``str.format``, checked when the
job file is parsed (never at format time):

- ``{name}``: a field the template kind knows (``{component}``, ``{target}``, ...); no attribute
  access or indexing (``{target.__doc__}``, ``{target[0]}``), no conversion (``{target!r}``), no
  nested fields (``{intensity:{w}}``), no positional ``{}`` or ``{0}``;
- ``{{`` and ``}}``: a literal brace;
- ``spec`` (after a ``:``) is ``[[fill]align][sign][0][width][.precision][type]`` with
  ``align`` one of ``< > ^`` (and ``=`` for numbers), ``width`` at most :data:`MAX_WIDTH` and
  ``precision`` at most :data:`MAX_PRECISION`; ``sign`` (``+ - space``), ``0`` and ``=`` only
  for number fields (``{intensity}``); ``type`` is ``s`` for text fields and one of
  ``e E f F g G %`` for number fields. Grouping (``,`` ``_``) and ``#`` are not part of it.

So a template's output is at most its literal text plus, per field, the longer of the value
and ``MAX_WIDTH`` characters: formatting costs nothing whatever the job file says.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: Widest field a spec may ask for (characters), and the most digits after the point.
MAX_WIDTH = 64
MAX_PRECISION = 17
TEXT, NUMBER = "text", "number"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SPEC = re.compile(r"(?:(?P<fill>[^{}])?(?P<align>[<>^=]))?(?P<sign>[-+ ])?(?P<zero>0)?"
                   r"(?P<width>\d+)?(?:\.(?P<precision>\d+))?(?P<type>[A-Za-z%])?")
_TYPES = {TEXT: "s", NUMBER: "eEfFgG%"}


class TemplateError(ValueError):
    """A template outside the language; ``column`` is the 0-based offset of the problem."""

    def __init__(self, message: str, column: int):
        super().__init__(message)
        self.column = column


@dataclass(frozen=True)
class Field:
    name: str
    spec: str


def parse_template(text: str, fields: Mapping[str, str]) -> list[str | Field]:
    """The parts of ``text`` (literal strings and :class:`Field`); ``fields`` maps each known
    field name to its kind (:data:`TEXT` or :data:`NUMBER`). TemplateError on anything else."""
    parts: list[str | Field] = []
    literal: list[str] = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "}":
            if text.startswith("}}", i):
                literal.append("}")
                i += 2
                continue
            raise TemplateError("a single '}' (write '}}' for a literal brace)", i)
        if ch != "{":
            literal.append(ch)
            i += 1
            continue
        if text.startswith("{{", i):
            literal.append("{")
            i += 2
            continue
        end = text.find("}", i + 1)
        if end < 0:
            raise TemplateError("a '{' that is never closed (write '{{' for a literal brace)", i)
        inner = text[i + 1:end]
        if "{" in inner:
            raise TemplateError("nested fields are not allowed", i)
        name, colon, spec = inner.partition(":")
        _check_field(name, spec if colon else "", fields, i)
        if literal:
            parts.append("".join(literal))
            literal = []
        parts.append(Field(name, spec))
        i = end + 1
    if literal:
        parts.append("".join(literal))
    return parts


def _check_field(name: str, spec: str, fields: Mapping[str, str], at: int) -> None:
    known = ", ".join("{" + f + "}" for f in fields)
    if not _NAME.fullmatch(name):
        if name == "" or name.isdigit():
            raise TemplateError(f"a positional field {{{name}}}; use a named one ({known})", at)
        if "!" in name:
            raise TemplateError(f"conversions ({{{name}}}) are not allowed; use a plain field", at)
        raise TemplateError(f"{{{name}}} is not a plain field name (no attribute access or indexing; "
                            f"known: {known})", at)
    if name not in fields:
        raise TemplateError(f"unknown field {{{name}}} (known: {known})", at)
    kind = fields[name]
    m = _SPEC.fullmatch(spec)
    if m is None:
        raise TemplateError(f"format spec {spec!r} of {{{name}}} is not "
                            "[[fill]align][sign][0][width][.precision][type]", at)
    width, precision, typ = m.group("width"), m.group("precision"), m.group("type")
    if width is not None and (len(width) > 3 or int(width) > MAX_WIDTH):
        raise TemplateError(f"width {width} in {{{name}:{spec}}} is over {MAX_WIDTH}", at)
    if precision is not None and (len(precision) > 3 or int(precision) > MAX_PRECISION):
        raise TemplateError(f"precision {precision} in {{{name}:{spec}}} is over {MAX_PRECISION}", at)
    if typ is not None and typ not in _TYPES[kind]:
        raise TemplateError(f"type {typ!r} in {{{name}:{spec}}} does not apply to a {kind} field "
                            f"(allowed: {', '.join(_TYPES[kind])})", at)
    if kind == TEXT and (m.group("sign") or m.group("zero") or m.group("align") == "="):
        raise TemplateError(f"{{{name}:{spec}}}: sign, '0' and '=' apply to numbers only", at)


def render(text: str, fields: Mapping[str, str], values: Mapping[str, Any]) -> str:
    """``text`` with each field replaced by ``format(values[name], spec)``."""
    out = []
    for part in parse_template(text, fields):
        if isinstance(part, str):
            out.append(part)
        else:
            value = values[part.name]
            out.append(format(float(value) if fields[part.name] == NUMBER else str(value), part.spec))
    return "".join(out)
