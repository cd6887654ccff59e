"""Expand a validated job into items: one output file each, applications depending on extractions.

An *item* makes one output: an :class:`ExtractItem` a component file, an :class:`ApplyItem` one
(component, target, intensity) layer. Items are grouped into *tasks* (the unit an executor
runs): each extraction is a task; the applications to one target form one task, so a worker
reads each target once however many components and intensities it receives.

Everything a user can get wrong is checked here, before any work starts: inputs that do not
exist, globs matching nothing, unknown readers/writers/estimators/parameters, unreadable joint
maps, two items writing one file, an output that is also an input. Errors carry the job file's
line (see :class:`usdemo.batch.jobfile.KeyLocator`).

Fingerprints (what the manifest compares to decide "up to date") hold only things that change
the output bytes: input SHA-256s, options, plugin versions, paths relative to the job file.
An application's fingerprint holds its component's *fingerprint key*, not the component file's
hash, so an application can be planned (and skipped) before its component is (re)extracted.
"""
from __future__ import annotations

import glob
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from .. import __version__
from ..atomic import sha256_file
from ..errors import OutputError, UsdemoError
from ..joint_map import DEFAULT_MIN_MATCH
from ..paths import check_input_file, contained_output, path_text_problem
from ..plugins import PluginHost, get_host
from ..usd.formats import LAYER_EXTENSIONS, READ_EXTENSIONS
from .jobfile import APPLICATION_FIELDS, COMPONENT_FIELDS, ApplySpec, ComponentSpec, Job, Options
from .templates import render

DEFAULT_ESTIMATOR = "variance-bbox"
COMPONENT_SUFFIXES = LAYER_EXTENSIONS
OVER_SUFFIXES = READ_EXTENSIONS


def fingerprint_key(fp: Mapping[str, Any]) -> str:
    """SHA-256 of a fingerprint's canonical JSON."""
    return hashlib.sha256(json.dumps(fp, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass(frozen=True)
class Input:
    """An input file: ``path`` absolute, ``rel`` as recorded (relative to the job dir, posix)."""

    path: str
    rel: str
    sha256: str


@dataclass
class Item:
    id: str                     # the output path relative to the output dir (posix): unique
    kind: str                   # "extract" | "apply"
    output: str                 # absolute output path
    label: str
    fingerprint: dict[str, Any]
    inputs: list[Input]
    where: tuple = ()           # job-file key of the template that named the output
    key: str = ""

    def __post_init__(self) -> None:
        self.key = fingerprint_key(self.fingerprint)


@dataclass
class ExtractItem(Item):
    component: str = ""
    neutral: Input | None = None
    emotional: Input | None = None
    estimator: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    read_options: dict[str, Any] = field(default_factory=dict)
    reader: str | None = None
    joint_map: str | None = None


@dataclass
class ApplyItem(Item):
    component: str = ""
    component_path: str = ""    # absolute path of the component file
    component_rel: str = ""
    target: Input | None = None
    intensity: float = 1.0
    params: dict[str, Any] = field(default_factory=dict)
    read_options: dict[str, Any] = field(default_factory=dict)
    reader: str | None = None
    writer: str | None = None
    joint_map: str | None = None
    over: str | None = None     # absolute asset path
    min_match: float = DEFAULT_MIN_MATCH
    feet: str = "planted"       # the feet stage's mode (usdemo.postprocess)
    carry: str | None = None    # absolute path of a carry layer (--carry)


@dataclass
class Plan:
    job: Job
    output_dir: Path
    components: dict[str, "ExtractItem | Input"]   # name -> extraction item, or the given file
    component_keys: dict[str, str]                  # name -> fingerprint key
    items: list[Item]

    def extractions(self) -> list[ExtractItem]:
        return [i for i in self.items if isinstance(i, ExtractItem)]

    def applications(self) -> list[ApplyItem]:
        return [i for i in self.items if isinstance(i, ApplyItem)]


def _rel(p: Path, root: Path) -> str:
    """``p`` relative to ``root`` as posix text if below it, else absolute."""
    try:
        return PurePosixPath(p.relative_to(root)).as_posix()
    except ValueError:
        return p.as_posix()


def read_options(opts: Options) -> dict[str, Any]:
    """The standard read options (:mod:`usdemo.records`) the job sets."""
    out: dict[str, Any] = {}
    if opts.units:
        out["units"] = opts.units
    if opts.drop_end_sites:
        out["drop_end_sites"] = True
    if opts.skeleton:
        out["skeleton"] = opts.skeleton
    return out




def _plugin_id(host: PluginHost, kind: str, record: Any) -> str:
    for reg in host.records[kind]:
        if reg.record is record:
            return f"{reg.name} {reg.distribution} {reg.version} {getattr(record, 'version', '')}".strip()
    return record.name


class _Planner:
    def __init__(self, job: Job, host: PluginHost):
        self.job, self.host = job, host
        self.root = job.dir
        self.out_root = (self.root / job.output_dir).resolve()
        self._sha: dict[str, str] = {}

    # -- helpers ---------------------------------------------------------------------------
    def input(self, raw: str, key: tuple, what: str) -> Input:
        problem = path_text_problem(raw)
        if problem is not None:
            raise self.job.error(f"{what} path: {problem}", key)
        p = (self.root / raw) if not os.path.isabs(raw) else Path(raw)
        if not p.exists():
            raise self.job.error(f"{what} {raw!r} does not exist (looked for {p})", key, f'"{raw}"')
        try:
            check_input_file(p, what)
        except UsdemoError as exc:
            raise self.job.error(f"{what} {raw!r} {exc.message}", key, f'"{raw}"') from None
        return self.input_at(p)

    def input_at(self, p: Path) -> Input:
        """The input ``p`` as given (a symbolic link stays a link): read and hashed at its real
        path, named by its job-relative path as written (docs/batch.md: the names, ``{target}``
        and the provenance are job-relative; the SHA-256 pins the content)."""
        real = str(p.resolve())
        if real not in self._sha:
            self._sha[real] = sha256_file(real)
        given = Path(os.path.abspath(p))
        return Input(path=real, rel=_rel(given, Path(os.path.abspath(self.root))), sha256=self._sha[real])

    def reader_id(self, path: str, name: str | None, key: tuple, raw: str | None = None) -> str:
        try:
            rec = self.host.by_extension("reader", path, name)
        except UsdemoError as exc:
            raise self.job.error(f"{Path(path).name}: {exc.message}", key, raw) from None
        return _plugin_id(self.host, "reader", rec)

    def joint_map(self, opts: Options, key: tuple) -> tuple[str | None, str | None]:
        if not opts.joint_map:
            return None, None
        from ..joint_map import load_joint_map
        where = self.where(key, "joint_map")
        inp = self.input(opts.joint_map, where, "joint map")
        try:
            load_joint_map(inp.path)
        except UsdemoError as exc:
            raise self.job.error(f"joint map: {exc}", where) from None
        return inp.path, inp.sha256

    def carry(self, opts: Options, key: tuple) -> tuple[str | None, str | None]:
        """The carry layer's (path, SHA-256), checked to be one, or (None, None)."""
        if not opts.carry:
            return None, None
        from ..carry.layer import load_carry
        where = self.where(key, "carry")
        inp = self.input(opts.carry, where, "carry layer")
        try:
            load_carry(inp.path)
        except UsdemoError as exc:
            raise self.job.error(f"carry: {exc}", where) from None
        return inp.path, inp.sha256

    def where(self, key: tuple, *names: str) -> tuple:
        """``key + names`` if the job defines it there, else the [defaults] key it inherits."""
        if key + names in self.job.locator.where or ("defaults", *names) not in self.job.locator.where:
            return key + names
        return ("defaults", *names)

    def estimator(self, opts: Options, key: tuple) -> tuple[str, Any]:
        name = opts.estimator or DEFAULT_ESTIMATOR
        try:
            spec = self.host.by_name("estimator", name)
        except UsdemoError as exc:
            raise self.job.error(exc.message, self.where(key, "estimator")) from None
        self.check_params(spec, opts.params, key)
        return name, spec

    def check_params(self, spec: Any, params: Mapping[str, Any], key: tuple) -> None:
        """Unknown names and values of the wrong type fail here, before any work."""
        from ..emotion_transfer import resolve_params
        for k, v in params.items():
            try:
                resolve_params(spec, {k: v})
            except UsdemoError as exc:
                raise self.job.error(exc.message, self.where(key, "params", k)) from None

    def output(self, rel: str, key: tuple) -> Path:
        """The output ``rel`` (a template's text) below the output directory, or the job is
        refused at ``key`` (absolute, leaving the directory, through a symbolic link, ...)."""
        try:
            return contained_output(self.out_root, rel)
        except OutputError as exc:
            raise self.job.error(exc.message, key) from None

    # -- components ------------------------------------------------------------------------
    def component(self, spec: ComponentSpec) -> "ExtractItem | Input":
        key = spec.key
        if spec.file is not None:
            inp = self.input(spec.file, key + ("file",), "component file")
            if Path(inp.path).suffix.lower() not in COMPONENT_SUFFIXES:
                raise self.job.error(f"component file {spec.file!r} is not a .emotion.usda file",
                                     key + ("file",))
            return inp
        opts = spec.options
        neutral = self.input(spec.neutral, key + ("neutral",), "neutral clip")
        emotional = self.input(spec.emotional, key + ("emotional",), "emotional clip")
        readers = [self.reader_id(i.path, opts.reader, key + (role,), f'"{raw}"')
                   for i, role, raw in ((neutral, "neutral", spec.neutral),
                                        (emotional, "emotional", spec.emotional))]
        est_name, est = self.estimator(opts, key)
        jm_path, jm_sha = self.joint_map(opts, key)
        fields = {"component": spec.name, "neutral": Path(neutral.rel).stem,
                  "emotional": Path(emotional.rel).stem}
        rel = render(spec.output, COMPONENT_FIELDS, fields)
        out = self.output(rel, spec.output_key)
        if out.suffix.lower() not in COMPONENT_SUFFIXES:
            raise self.job.error(f"component output {rel!r} must end in .emotion.usda (or .usdc/.usd)",
                                 spec.output_key)
        fp = {"kind": "extract", "usdemo": __version__, "component": spec.name,
              "neutral": [neutral.rel, neutral.sha256], "emotional": [emotional.rel, emotional.sha256],
              "readers": readers, "read_options": read_options(opts), "estimator": _plugin_id(self.host, "estimator", est),
              "params": dict(sorted(opts.params.items())),
              "default_params": {k: v for k, v in sorted(est.default_params.items())},
              "joint_map": jm_sha, "output": _rel(out, self.out_root)}
        return ExtractItem(
            id=_rel(out, self.out_root), kind="extract", output=str(out),
            label=f"extract {spec.name} <- {Path(neutral.rel).name} + {Path(emotional.rel).name}",
            fingerprint=fp, inputs=[neutral, emotional] + ([self.input_at(Path(jm_path))] if jm_path else []),
            where=spec.output_key, component=spec.name, neutral=neutral, emotional=emotional, estimator=est_name,
            params=dict(opts.params), read_options=read_options(opts), reader=opts.reader,
            joint_map=jm_path)

    # -- applications ----------------------------------------------------------------------
    def targets(self, spec: ApplySpec) -> list[tuple[Path, str]]:
        out: dict[str, tuple[Path, str]] = {}
        for pattern in spec.targets:
            base = pattern if os.path.isabs(pattern) else str(self.root / pattern)
            hits = sorted(glob.glob(base, recursive=True))
            hits = [h for h in hits if os.path.isfile(h)]
            if not hits:
                what = "matches no file" if glob.has_magic(pattern) else "does not exist"
                raise self.job.error(f"target {pattern!r} {what} (relative to {self.root})",
                                     spec.key + ("targets",), f'"{pattern}"')
            for h in hits:
                # a symlinked target keeps its own name ({target}, provenance); overlapping
                # patterns still give one item per path
                p = Path(os.path.abspath(h))
                out.setdefault(str(p), (p, pattern))
        return list(out.values())

    def applications(self, spec: ApplySpec, comps: Mapping[str, "ExtractItem | Input"],
                     comp_keys: Mapping[str, str]) -> list[ApplyItem]:
        key = spec.key
        opts = spec.options
        for name in spec.components:
            c = comps[name]
            if isinstance(c, ExtractItem) and opts.params:
                self.check_params(self.host.by_name("estimator", c.estimator), opts.params, key)
        writer_name = opts.writer
        min_match = DEFAULT_MIN_MATCH if opts.min_match is None else opts.min_match
        jm_path, jm_sha = self.joint_map(opts, key)
        carry_path, carry_sha = self.carry(opts, key)
        feet = opts.feet or "planted"
        # an output is made again when the feet stage (its mode or its code) changes
        feet_id = [feet, _plugin_id(self.host, "postprocess", self.host.by_name("postprocess", "feet"))] \
            if feet != "off" else ["off"]
        items: list[ApplyItem] = []
        for tpath, pattern in self.targets(spec):
            target = self.input_at(tpath)
            reader = self.reader_id(target.path, opts.reader, key + ("targets",), f'"{pattern}"')
            over_path = over_sha = None
            over_i: Input | None = None
            if opts.over:
                if opts.over is True:
                    over_p = tpath
                else:
                    over_p = self.root / self._fields_fmt(opts.over, spec, tpath, "", 1.0)
                if not over_p.exists():
                    raise self.job.error(f"over asset {str(over_p)!r} (for target {target.rel}) does not "
                                         "exist", key + ("over",))
                if over_p.suffix.lower() not in OVER_SUFFIXES:
                    raise self.job.error(f"over: an override layer sits over a USD asset "
                                         f"({', '.join(OVER_SUFFIXES)}); {_rel(over_p, self.root.resolve())} "
                                         "is not one", key + ("over",))
                over_i = self.input_at(over_p)
                over_path, over_sha = over_i.path, over_i.sha256
            for name in spec.components:
                c = comps[name]
                comp_path = c.output if isinstance(c, ExtractItem) else c.path
                for x in spec.intensities:
                    rel = self._fields_fmt(spec.output, spec, tpath, name, x)
                    out = self.output(rel, spec.output_key)
                    try:
                        w = self.host.by_extension("writer", out, writer_name)
                    except UsdemoError as exc:
                        raise self.job.error(f"output {rel!r}: {exc.message}", spec.output_key) from None
                    if over_path and w.name != "usdskel":
                        raise self.job.error(f"output {rel!r}: an override layer (over) is written by the USD "
                                             f"writer (.usda, .usdc, .usd), not by {w.name!r}", spec.output_key)
                    fp = {"kind": "apply", "usdemo": __version__, "component": [name, comp_keys[name]],
                          "target": [target.rel, target.sha256], "reader": reader,
                          "read_options": read_options(opts),
                          "intensity": x, "params": dict(sorted(opts.params.items())),
                          "writer": _plugin_id(self.host, "writer", w), "joint_map": jm_sha,
                          "feet": feet_id,
                          # only a stricter or looser threshold than the default changes it, so
                          # outputs recorded before it existed stay up to date
                          **({"min_match": min_match} if min_match != DEFAULT_MIN_MATCH else {}),
                          "over": [_rel(Path(over_path), self.root.resolve()), over_sha] if over_path else None,
                          **({"carry": carry_sha} if carry_sha else {}),
                          "output": _rel(out, self.out_root)}
                    inputs = [target] + ([self.input_at(Path(jm_path))] if jm_path else []) + \
                        ([self.input_at(Path(carry_path))] if carry_path else []) + \
                        ([over_i] if over_i is not None and over_i.path != target.path else [])
                    if not isinstance(c, ExtractItem):
                        inputs.append(c)
                    items.append(ApplyItem(
                        id=_rel(out, self.out_root), kind="apply", output=str(out),
                        label=f"apply {name} x{x:g} -> {Path(target.rel).name}", fingerprint=fp,
                        inputs=inputs, where=spec.output_key, component=name, component_path=comp_path,
                        component_rel=_rel(Path(comp_path), self.root.resolve()), target=target,
                        intensity=x, params=dict(opts.params), read_options=read_options(opts),
                        reader=opts.reader,
                        writer=writer_name, joint_map=jm_path, over=over_path, min_match=min_match,
                        feet=feet, carry=carry_path))
        return items

    def _fields_fmt(self, template: str, spec: ApplySpec, tpath: Path, comp: str, x: float) -> str:
        tdir = _rel(tpath.parent, Path(os.path.abspath(self.root)))
        fields = {"component": comp, "target": tpath.stem, "target_name": tpath.name,
                  "target_dir": tdir if not os.path.isabs(tdir) else tdir.lstrip("/"),
                  "target_ext": tpath.suffix.lstrip("."), "intensity": x}
        return render(template, APPLICATION_FIELDS, fields)


def build_plan(job: Job, host: PluginHost | None = None) -> Plan:
    """Every item of ``job``, validated; an InputError at the job file's line on the first problem."""
    host = host or get_host()
    pl = _Planner(job, host)
    comps: dict[str, ExtractItem | Input] = {}
    keys: dict[str, str] = {}
    items: list[Item] = []
    for name, spec in job.components.items():
        c = pl.component(spec)
        comps[name] = c
        if isinstance(c, ExtractItem):
            keys[name] = c.key
            items.append(c)
        else:
            keys[name] = "file:" + c.sha256
    for spec in job.applies:
        items.extend(pl.applications(spec, comps, keys))
    _check_outputs(job, items)
    return Plan(job=job, output_dir=pl.out_root, components=comps, component_keys=keys, items=items)


def _check_outputs(job: Job, items: list[Item]) -> None:
    seen: dict[str, Item] = {}
    inputs: dict[str, str] = {}
    for it in items:
        for i in it.inputs:
            inputs.setdefault(os.path.normcase(i.path), i.rel)
    for it in items:
        k = os.path.normcase(it.output)
        if k in seen:
            other = seen[k]
            raise job.error(f"two items would write {it.id}: '{other.label}' and '{it.label}'; make "
                            "the output template tell them apart (e.g. add {component}, {target} "
                            "or {intensity})", it.where)
        seen[k] = it
        if k in inputs:
            raise job.error(f"output {it.id} would overwrite the input {inputs[k]}", it.where)
