"""The batch job file: TOML, parsed with :mod:`tomllib` and validated with line numbers.

Format (version 1; every relative path is relative to the job file's directory, not the cwd)::

    version = 1                      # optional
    [defaults]                       # options shared with the single commands
    estimator = "variance-bbox"      # estimator name (``usdemo plugins``)
    params = { }                     # estimator parameters (str, int, float, bool)
    units = "cm"                     # read option for unitless formats (BVH): cm, m, mm, inch
    drop_end_sites = false           # read option: drop BVH End Sites
    skeleton = "/Root/Skeleton"      # read option: the Skeleton prim of stages holding several
    reader = "bvh"                   # force a reader / writer by name (default: by extension)
    writer = "usdskel"
    joint_map = "maps/bandai.json"   # joint map file handed to extract/apply
    over = false                     # true: each output is an override layer over its target;
                                     # a string: the asset path template to sit over
    min_match = 0.8                  # share of a target's animated joints that must match the
                                     # component, else that item fails (0: apply anyway)
    feet = "planted"                 # the feet stage after each application: planted, target, off
    [output]
    dir = "out"                                          # root of every output
    component = "components/{component}.emotion.usda"    # per component
    application = "{component}/{target}_x{intensity}.usda"

    [components.tired]               # extracted from a pair ...
    neutral = "data/walk_normal.bvh"
    emotional = "data/walk_tired.bvh"
    [components.proud]               # ... or an existing library file, applied as it is
    file = "library/proud.emotion.usda"

    [[apply]]
    components = ["tired", "proud"]  # names, or "*" for all
    targets = ["data/run_*.bvh"]     # glob patterns (``**`` recursive), sorted, de-duplicated
    intensities = [0.5, 1.0]         # default [1.0]
    # output, over, feet, params, units, reader, writer, joint_map, min_match, carry override the defaults here

Template fields: components ``{component} {neutral} {emotional}`` (input stems); applications
``{component} {target} {target_name} {target_dir} {target_ext} {intensity}`` (``{target}`` is the
file name without its last suffix, ``{target_dir}`` its directory relative to the job file);
plain fields only, with a bounded format spec (``{intensity:.2f}``, ``{target:>12}``; see
:mod:`usdemo.batch.templates`). Every output a template makes lies below ``[output] dir``: an
absolute path, a ``..`` leaving it, or a symbolic-link directory inside it refuses the job
(:func:`usdemo.paths.contained_output`).

Line numbers: tomllib reports them for syntax errors only. For semantic errors (unknown key,
wrong type, missing input, ...) :class:`KeyLocator` scans the text for the line where each key
is defined (table headers, ``[[array]]`` indices, dotted keys, one-line inline tables; it skips
multi-line strings and arrays). A key it cannot place (one inside a multi-line inline value) is
reported at its nearest enclosing key or table.
"""
from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..bvh import UNITS as BVH_UNITS
from ..errors import InputError
from ..paths import check_input_file, path_text_problem
from ..postprocess import FEET_MODES
from ..textdata import load_toml
from .templates import NUMBER, TEXT, TemplateError, parse_template

FORMAT_VERSION = 1
UNITS = tuple(BVH_UNITS)  # the BVH reader's ``units`` names: cm, m, mm, inch
OPTION_KEYS = ("estimator", "params", "units", "drop_end_sites", "skeleton", "reader", "writer",
               "joint_map", "over", "min_match", "feet", "carry")
TOP_KEYS = ("version", "defaults", "output", "components", "apply")
OUTPUT_KEYS = ("dir", "component", "application")
COMPONENT_KEYS = ("neutral", "emotional", "file", "output") + tuple(k for k in OPTION_KEYS
                                                                    if k not in ("min_match", "feet", "carry"))
APPLY_KEYS = ("components", "targets", "intensities", "output") + tuple(k for k in OPTION_KEYS
                                                                        if k != "estimator")
DEFAULT_OUTPUT = {"dir": "out", "component": "components/{component}.emotion.usda",
                  "application": "{component}/{target}_x{intensity}.usda"}
#: template fields and their kinds (:mod:`usdemo.batch.templates`)
COMPONENT_FIELDS = {"component": TEXT, "neutral": TEXT, "emotional": TEXT}
APPLICATION_FIELDS = {"component": TEXT, "target": TEXT, "target_name": TEXT, "target_dir": TEXT,
                      "target_ext": TEXT, "intensity": NUMBER}

KeyPath = tuple[Any, ...]


# -- locating keys in the text -------------------------------------------------------------
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _split_key(s: str) -> list[str] | None:
    """``a."b.c".d`` -> ["a", "b.c", "d"]; None if ``s`` is not a key."""
    parts, i, s = [], 0, s.strip()
    while i < len(s):
        while i < len(s) and s[i] in " \t":
            i += 1
        if i < len(s) and s[i] in "\"'":
            q = s[i]
            j = s.find(q, i + 1)
            if j < 0:
                return None
            parts.append(s[i + 1:j])
            i = j + 1
        else:
            m = _BARE.match(s, i)
            if not m:
                return None
            parts.append(m.group(0))
            i = m.end()
        while i < len(s) and s[i] in " \t":
            i += 1
        if i < len(s):
            if s[i] != ".":
                return None
            i += 1
    return parts or None


def _scan_value_end(lines: list[str], row: int, col: int) -> tuple[int, int]:
    """(row, col) just past the value starting at lines[row][col] (strings/brackets aware)."""
    depth, r, c = 0, row, col
    while r < len(lines):
        line = lines[r]
        while c < len(line):
            ch = line[c]
            if line.startswith('"""', c) or line.startswith("'''", c):
                q = line[c:c + 3]
                c += 3
                while True:
                    j = lines[r].find(q, c)
                    if j >= 0:
                        c = j + 3
                        line = lines[r]
                        break
                    r, c = r + 1, 0
                    if r >= len(lines):
                        return r, 0
                continue
            if ch in "\"'":
                j = c + 1
                while j < len(line) and line[j] != ch:
                    j += 2 if (ch == '"' and line[j] == "\\") else 1
                c = j + 1
                continue
            if ch == "#":
                break
            if ch in "[{":
                depth += 1
            elif ch in "]}":
                depth -= 1
            c += 1
        if depth <= 0:
            return r, len(line)
        r, c = r + 1, 0
    return r, 0


class KeyLocator:
    """Maps key paths (``("apply", 0, "targets")``) to the 1-based line (and column) defining them."""

    def __init__(self, text: str):
        self.lines = text.splitlines()
        self.where: dict[KeyPath, tuple[int, int, int]] = {}  # path -> (line, col, last line)
        counts: dict[tuple[str, ...], int] = {}
        table: KeyPath = ()
        row = 0
        while row < len(self.lines):
            raw = self.lines[row]
            s = raw.strip()
            indent = len(raw) - len(raw.lstrip())
            if s.startswith("[["):
                end = s.find("]]")
                parts = _split_key(s[2:end]) if end > 0 else None
                if parts:
                    key = tuple(parts)
                    idx = counts.get(key, 0)
                    counts[key] = idx + 1
                    table = key[:-1] + (key[-1], idx)
                    self.where.setdefault(key, (row + 1, indent + 1, row + 1))
                    self.where[table] = (row + 1, indent + 1, row + 1)
                row += 1
                continue
            if s.startswith("["):
                end = s.find("]")
                parts = _split_key(s[1:end]) if end > 0 else None
                if parts:
                    table = self._resolve(tuple(parts), counts)
                    for n in range(1, len(table) + 1):  # [a.b] defines a too, implicitly
                        self.where.setdefault(table[:n], (row + 1, indent + 1, row + 1))
                row += 1
                continue
            eq = self._find_eq(raw)
            if eq is not None:
                parts = _split_key(raw[:eq])
                if parts:
                    path = table + tuple(parts)
                    vstart = eq + 1
                    while vstart < len(raw) and raw[vstart] in " \t":
                        vstart += 1
                    end_row, _ = _scan_value_end(self.lines, row, vstart)
                    end_row = min(end_row, len(self.lines) - 1)
                    self.where.setdefault(path, (row + 1, indent + 1, end_row + 1))
                    if raw[vstart:vstart + 1] == "{" and end_row == row:
                        self._inline(path, raw, vstart, row)
                    row = end_row + 1
                    continue
            row += 1

    @staticmethod
    def _resolve(parts: tuple[str, ...], counts: dict[tuple[str, ...], int]) -> KeyPath:
        # [apply.params] after [[apply]] refers to the last apply element
        out: list[Any] = []
        for i, p in enumerate(parts):
            out.append(p)
            n = counts.get(tuple(parts[:i + 1]))
            if n:
                out.append(n - 1)
        return tuple(out)

    @staticmethod
    def _find_eq(line: str) -> int | None:
        quote = None
        for i, ch in enumerate(line):
            if quote:
                if ch == quote:
                    quote = None
            elif ch in "\"'":
                quote = ch
            elif ch == "#":
                return None
            elif ch == "=":
                return i
        return None

    def _inline(self, path: KeyPath, raw: str, start: int, row: int) -> None:
        for m in re.finditer(r"[{,]\s*([A-Za-z0-9_\-\"'.]+)\s*=", raw[start:]):
            parts = _split_key(m.group(1))
            if parts:
                self.where.setdefault(path + tuple(parts), (row + 1, start + m.start(1) + 1, row + 1))

    def locate(self, path: KeyPath, needle: str | None = None) -> tuple[int | None, int | None]:
        """(line, column) of ``path``; with ``needle``, the column of that text in the value."""
        p = tuple(path)
        while p and p not in self.where:
            p = p[:-1]
        if not p:
            return None, None
        line, col, last = self.where[p]
        if needle is not None:
            for r in range(line - 1, min(last, len(self.lines))):
                c = self.lines[r].find(needle, col - 1 if r == line - 1 else 0)
                if c >= 0:
                    return r + 1, c + 1
        return line, col


# -- the validated job -----------------------------------------------------------------------
@dataclass(frozen=True)
class Options:
    """Options shared with the single commands; ``None`` means "not set here"."""

    estimator: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    units: str | None = None
    drop_end_sites: bool | None = None
    skeleton: str | None = None
    reader: str | None = None
    writer: str | None = None
    joint_map: str | None = None
    over: bool | str | None = None
    min_match: float | None = None
    feet: str | None = None
    carry: str | None = None     # a carry layer ('usdemo learn'), applications only

    def merged(self, over: "Options") -> "Options":
        """These options with those set in ``over`` taking precedence (params merged key by key)."""
        return Options(
            estimator=over.estimator or self.estimator,
            params={**self.params, **over.params},
            units=over.units or self.units, reader=over.reader or self.reader,
            drop_end_sites=self.drop_end_sites if over.drop_end_sites is None else over.drop_end_sites,
            skeleton=over.skeleton or self.skeleton,
            writer=over.writer or self.writer, joint_map=over.joint_map or self.joint_map,
            over=self.over if over.over is None else over.over,
            min_match=self.min_match if over.min_match is None else over.min_match,
            feet=over.feet or self.feet, carry=over.carry or self.carry)


@dataclass(frozen=True)
class ComponentSpec:
    """A ``[components.NAME]`` table: extracted from ``neutral``+``emotional``, or read from ``file``."""

    name: str
    neutral: str | None
    emotional: str | None
    file: str | None
    output: str
    options: Options
    key: KeyPath
    output_key: KeyPath = ()     # where the output template is defined


@dataclass(frozen=True)
class ApplySpec:
    """One ``[[apply]]`` table: components x targets x intensities."""

    index: int
    components: tuple[str, ...]
    targets: tuple[str, ...]
    intensities: tuple[float, ...]
    output: str
    options: Options
    key: KeyPath
    output_key: KeyPath = ()


@dataclass(frozen=True)
class Job:
    path: Path
    text: str
    output_dir: str
    components: dict[str, ComponentSpec]
    applies: tuple[ApplySpec, ...]
    defaults: Options
    locator: KeyLocator = field(repr=False)

    @property
    def dir(self) -> Path:
        """The absolute directory relative paths in the job are resolved against."""
        return self.path.absolute().parent

    def error(self, message: str, key: KeyPath = (), needle: str | None = None) -> InputError:
        """An InputError at the line (and column) where ``key`` is defined."""
        line, col = self.locator.locate(key, needle)
        return InputError(message, path=self.path, line=line, column=col)


class _Checker:
    """Type checks that raise at the offending key's line."""

    def __init__(self, path: Path, locator: KeyLocator):
        self.path, self.locator = path, locator

    def fail(self, message: str, key: KeyPath, needle: str | None = None) -> InputError:
        line, col = self.locator.locate(key, needle)
        return InputError(message, path=self.path, line=line, column=col)

    def keys(self, table: Mapping[str, Any], allowed: tuple[str, ...], key: KeyPath, what: str) -> None:
        for k in table:
            if k not in allowed:
                near = difflib.get_close_matches(k, allowed, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else f" (known: {', '.join(allowed)})"
                raise self.fail(f"unknown key {k!r} in {what}{hint}", key + (k,))

    def string(self, v: Any, key: KeyPath, what: str, path: bool = False) -> str:
        """A non-empty string; with ``path``, one the OS can take (no NUL, names <= 255 bytes)."""
        if not isinstance(v, str) or not v.strip():
            raise self.fail(f"{what} must be a non-empty string, got {_show(v)}", key)
        if path:
            self.path_text(v, key, what)
        return v

    def path_text(self, v: str, key: KeyPath, what: str) -> None:
        problem = path_text_problem(v)
        if problem is not None:
            raise self.fail(f"{what} {_clip(v)!r}: {problem}", key)

    def table(self, v: Any, key: KeyPath, what: str) -> Mapping[str, Any]:
        if not isinstance(v, dict):
            raise self.fail(f"{what} must be a table, got {_show(v)}", key)
        return v

    def strings(self, v: Any, key: KeyPath, what: str) -> tuple[str, ...]:
        items = [v] if isinstance(v, str) else v
        if not isinstance(items, list) or not items or not all(isinstance(s, str) and s for s in items):
            raise self.fail(f"{what} must be a string or a non-empty list of strings, got {_show(v)}", key)
        for s in items:
            self.path_text(s, key, what)
        return tuple(items)

    def options(self, t: Mapping[str, Any], key: KeyPath) -> Options:
        kw: dict[str, Any] = {}
        for name in ("estimator", "reader", "writer", "joint_map", "skeleton", "carry"):
            if name in t:
                kw[name] = self.string(t[name], key + (name,), name, path=name in ("joint_map", "carry"))
        if "units" in t:
            u = t["units"]
            if u not in UNITS:
                raise self.fail(f"units must be one of {', '.join(UNITS)}, got {_show(u)}", key + ("units",))
            kw["units"] = u
        if "drop_end_sites" in t:
            if not isinstance(t["drop_end_sites"], bool):
                raise self.fail(f"drop_end_sites must be true or false, got {_show(t['drop_end_sites'])}",
                                key + ("drop_end_sites",))
            kw["drop_end_sites"] = t["drop_end_sites"]
        if "params" in t:
            p = self.table(t["params"], key + ("params",), "params")
            for k, v in p.items():
                if not isinstance(v, (str, int, float, bool)):
                    raise self.fail(f"estimator parameter {k!r} must be a string, number or boolean, "
                                    f"got {_show(v)}", key + ("params", k))
            kw["params"] = dict(p)
        if "feet" in t:
            if t["feet"] not in FEET_MODES:
                raise self.fail(f"feet must be one of {', '.join(FEET_MODES)}, got {_show(t['feet'])}",
                                key + ("feet",))
            kw["feet"] = t["feet"]
        if "over" in t:
            o = t["over"]
            if not isinstance(o, (bool, str)) or o == "":
                raise self.fail(f"over must be true, false or an asset path template, got {_show(o)}",
                                key + ("over",))
            if isinstance(o, str):
                self.template(o, key + ("over",), APPLICATION_FIELDS, "over")
            kw["over"] = o
        if "min_match" in t:
            m = t["min_match"]
            if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0 <= m <= 1:
                raise self.fail(f"min_match must be a share from 0 to 1, got {_show(m)}", key + ("min_match",))
            kw["min_match"] = float(m)
        return Options(**kw)

    def template(self, v: Any, key: KeyPath, fields: Mapping[str, str], what: str) -> str:
        """A template string in the bounded language of :mod:`usdemo.batch.templates`."""
        s = self.string(v, key, what, path=True)
        try:
            parse_template(s, fields)
        except TemplateError as exc:
            raise self.fail(f"{what} template {_clip(s)!r}: {exc}", key, s[exc.column:exc.column + 20]
                            or None) from None
        return s


def _clip(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters for a one-line message."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _show(v: Any) -> str:
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return "an array" if v else "an empty array"
    return _clip(repr(v))


def parse_toml(text: str, path: Path) -> dict[str, Any]:
    """``tomllib.loads(text)``; a syntax error, a nesting too deep or an integer too long is an
    InputError at its line and column in ``path``."""
    return load_toml(text, path, "TOML file")


def read_toml(path: str | Path, what: str) -> tuple[str, dict[str, Any]]:
    """The text and the parsed table of the TOML file at ``path`` (the job file, an evaluation
    case file). Errors are InputErrors naming the file and, for a syntax error or a byte that is
    not UTF-8, the line; ``what`` ("job file") names the kind of file in them."""
    p = check_input_file(path, what, expected=f"a TOML {what}")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise InputError(f"{what} is not UTF-8 text", path=p, line=line) from None
    return text, load_toml(text, p, what)


def parse_job_text(text: str, path: Path, data: dict[str, Any] | None = None) -> Job:
    """Validate ``text`` (the job file at ``path``; ``data`` its table if already parsed) into a
    Job; InputError with line on any problem."""
    if data is None:
        data = parse_toml(text, path)
    loc = KeyLocator(text)
    ck = _Checker(path, loc)
    ck.keys(data, TOP_KEYS, (), "the job file")
    if "version" in data and data["version"] != FORMAT_VERSION:
        raise ck.fail(f"job file version {data['version']!r} is not supported (this usdemo reads "
                      f"version {FORMAT_VERSION})", ("version",))
    defaults_t = ck.table(data.get("defaults", {}), ("defaults",), "[defaults]")
    ck.keys(defaults_t, OPTION_KEYS, ("defaults",), "[defaults]")
    defaults = ck.options(defaults_t, ("defaults",))

    out_t = ck.table(data.get("output", {}), ("output",), "[output]")
    ck.keys(out_t, OUTPUT_KEYS, ("output",), "[output]")
    out_dir = ck.string(out_t.get("dir", DEFAULT_OUTPUT["dir"]), ("output", "dir"), "output.dir", path=True)
    comp_tpl = ck.template(out_t.get("component", DEFAULT_OUTPUT["component"]),
                           ("output", "component"), COMPONENT_FIELDS, "output.component")
    app_tpl = ck.template(out_t.get("application", DEFAULT_OUTPUT["application"]),
                          ("output", "application"), APPLICATION_FIELDS, "output.application")

    comps_t = ck.table(data.get("components", {}), ("components",), "[components]")
    components: dict[str, ComponentSpec] = {}
    for name, t in comps_t.items():
        key = ("components", name)
        if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
            raise ck.fail(f"component name {name!r} must be letters, digits, '_', '.' or '-'", key)
        t = ck.table(t, key, f"[components.{name}]")
        ck.keys(t, COMPONENT_KEYS, key, f"[components.{name}]")
        has_pair = "neutral" in t or "emotional" in t
        if "file" in t and has_pair:
            raise ck.fail(f"component {name!r} gives both 'file' and a neutral/emotional pair; "
                          "give one", key + ("file",))
        if "file" not in t:
            for role in ("neutral", "emotional"):
                if role not in t:
                    raise ck.fail(f"component {name!r} needs '{role}' (or 'file' for an existing "
                                  "component)", key)
        opts = ck.options(t, key)
        if "file" in t and (opts.estimator or opts.params or opts.units or opts.reader or opts.skeleton
                            or opts.drop_end_sites is not None or opts.joint_map or "output" in t):
            raise ck.fail(f"component {name!r} is read from 'file'; extraction options do not "
                          "apply to it", key + ("file",))
        components[name] = ComponentSpec(
            name=name,
            neutral=ck.string(t["neutral"], key + ("neutral",), "neutral", path=True) if "file" not in t else None,
            emotional=ck.string(t["emotional"], key + ("emotional",), "emotional", path=True) if "file" not in t else None,
            file=ck.string(t["file"], key + ("file",), "file", path=True) if "file" in t else None,
            output=ck.template(t["output"], key + ("output",), COMPONENT_FIELDS, "output")
            if "output" in t else comp_tpl,
            options=defaults.merged(opts), key=key,
            output_key=key + ("output",) if "output" in t else ("output", "component"))

    apply_raw = data.get("apply", [])
    if isinstance(apply_raw, dict):
        apply_raw = [apply_raw]
    if not isinstance(apply_raw, list):
        raise ck.fail("apply must be an array of tables ([[apply]])", ("apply",))
    applies: list[ApplySpec] = []
    for i, t in enumerate(apply_raw):
        key = ("apply", i)
        t = ck.table(t, key, "[[apply]]")
        ck.keys(t, APPLY_KEYS, key, "[[apply]]")
        for req in ("components", "targets"):
            if req not in t:
                raise ck.fail(f"[[apply]] needs '{req}'", key)
        names = ck.strings(t["components"], key + ("components",), "components")
        if names == ("*",):
            names = tuple(components)
            if not names:
                raise ck.fail("components = \"*\" but the job defines no components", key + ("components",))
        for n in names:
            if n not in components:
                near = difflib.get_close_matches(n, list(components), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else \
                    f" (defined: {', '.join(components) or 'none'})"
                raise ck.fail(f"unknown component {n!r}{hint}", key + ("components",), f'"{n}"')
        targets = ck.strings(t["targets"], key + ("targets",), "targets")
        ints = t.get("intensities", [1.0])
        if isinstance(ints, (int, float)) and not isinstance(ints, bool):
            ints = [ints]
        bad = [x for x in ints if isinstance(x, bool) or not isinstance(x, (int, float))] \
            if isinstance(ints, list) else [ints]
        if not isinstance(ints, list) or not ints or bad:
            got = f"{_show(bad[0])} in the list" if isinstance(ints, list) and bad else _show(ints)
            raise ck.fail(f"intensities must be a number or a non-empty list of numbers, got {got}",
                          key + ("intensities",))
        for x in ints:
            try:
                finite = math.isfinite(float(x))
            except OverflowError:  # an integer past float's range (1 followed by 400 zeros)
                finite = False
            if not finite:
                raise ck.fail(f"intensities must be finite numbers, got {_show(x)}", key + ("intensities",))
        ints = [float(x) for x in ints]
        twice = [x for x in dict.fromkeys(ints) if ints.count(x) > 1]
        if twice:
            raise ck.fail(f"intensities lists {twice[0]:g} twice", key + ("intensities",))
        opts = ck.options(t, key)
        applies.append(ApplySpec(
            index=i, components=tuple(dict.fromkeys(names)), targets=targets, intensities=tuple(ints),
            output=ck.template(t["output"], key + ("output",), APPLICATION_FIELDS, "output")
            if "output" in t else app_tpl,
            options=defaults.merged(opts), key=key,
            output_key=key + ("output",) if "output" in t else ("output", "application")))
    if not components:
        raise ck.fail("the job defines no components ([components.NAME])", ())
    return Job(path=path, text=text, output_dir=out_dir, components=components,
               applies=tuple(applies), defaults=defaults, locator=loc)


def load_job(path: str | Path) -> Job:
    """Read and validate the job file at ``path`` (syntax and schema; inputs are checked by the plan)."""
    p = Path(path)
    text, data = read_toml(p, "job file")
    return parse_job_text(text, p, data)
