"""The carry layer file (``*.carry.usda`` by convention): a CarryModel as a small USD layer.

Readable with ``usdcat``::

    #usda 1.0
    (
        customLayerData = {
            dictionary usdemo = { string command = "usdemo learn ..."; dictionary sources = {
                dictionary "000" = { string action = "walk"; string path = ...; string sha256 = ...;
                                     string session = "dataset-2"; string style = "elderly" } ... } }
            dictionary usdemoCarry = {
                int formatVersion = 1
                string neutral = "normal"
                string[] actions = ["walk", "run", ...]
                string[] styles = ["dataset-2/elderly", ...]
                dictionary params = { double lambda_joint = 3; ... }
                dictionary pairs = { dictionary "00" = { string source = "walk"; string target = "run";
                    string[] styles = [...]; dictionary heldOut = { double amplitude = 0.12; ... } } ... }
                dictionary samples = { dictionary "000" = { string action = "walk"; string style = "dataset-2/elderly" } ... }
                dictionary recognition = { dictionary "00" = { string action = "walk"; string path = ...;
                                           string session = ... } ... }
            }
        }
        defaultPrim = "Carry"
    )
    def Scope "Carry"
    {
        uniform string[] joints = [...]
        uniform double[] samples:posture = [...] ( customData = { int64[] shape = [N, J, 4] } )
        uniform double[] samples:lean = [...]            # (N, J, 4) the parts of each sample
        uniform double[] samples:amplitude = [...]       # (N, J, 1)   (style, action), in order
        uniform double[] samples:timing = [...]          # (N, 1, 1)
        uniform double[] recognition:sigma = [...]       # (N, J) rad/s of the N neutral clips
        uniform double[] recognition:posture = [...]     # (N, J, 4)
    }

A held-out quality that could not be measured (fewer than two styles) is absent from heldOut.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_output
from ..errors import InputError, OutputError
from ..provenance import make_provenance
from ..usd.formats import LAYER_EXTENSIONS
from .model import FORMAT_VERSION, CarryModel, NeutralSignature, PairMap
from .parts import PARTS

META_KEY = "usdemoCarry"
PRIM_NAME = "Carry"


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def save_carry(model: CarryModel, path: str | os.PathLike, *, force: bool = False,
               argv: list[str] | None = None) -> Path:
    """Write ``model`` to ``path`` (.usda/.usdc/.usd) atomically; the sources, with their SHA-256,
    go to the provenance."""
    from ..usd.carry_layer import write_layer

    out = Path(path)
    if out.suffix.lower() not in LAYER_EXTENSIONS:
        raise OutputError(f"a carry layer is a {', '.join(LAYER_EXTENSIONS)} layer (NAME.carry.usda by "
                          f"convention), not {out.suffix or 'no extension'!r}", path=out)
    pairs = list(model.pairs.values())
    meta: dict[str, Any] = {
        "formatVersion": model.format_version, "neutral": model.neutral, "actions": list(model.actions),
        "styles": list(model.styles), "params": {k: v for k, v in model.params.items() if not isinstance(v, list)},
        "pairs": [{"source": m.source, "target": m.target, "styles": list(m.styles),
                   "heldOut": {k: _num(v) for k, v in m.held_out.items() if math.isfinite(v)}} for m in pairs],
        "recognition": [{"action": r.action, "session": r.session, "path": r.path} for r in model.recognition],
    }
    left = model.params.get("left_out")
    if left:
        meta["leftOut"] = list(left)
    keys = list(model.samples)
    meta["samples"] = [{"style": st, "action": a} for st, a in keys]
    arrays: dict[str, np.ndarray] = {}
    if keys:
        for part in PARTS:
            arrays[f"samples:{part}"] = np.stack([model.samples[k][part] for k in keys])
    if model.recognition:
        arrays["recognition:sigma"] = np.stack([r.sigma for r in model.recognition])
        arrays["recognition:posture"] = np.stack([r.posture for r in model.recognition])
    prov = make_provenance(model.sources, argv=argv)
    with atomic_output(out, inputs=[s["path"] for s in model.sources], force=force) as tmp:
        write_layer(META_KEY, PRIM_NAME, meta, prov, list(model.joints), arrays, tmp)
    return out


def load_carry(path: str | os.PathLike) -> CarryModel:
    """Read a carry layer written by :func:`save_carry`; InputError naming the file otherwise."""
    from ..paths import check_input_file
    from ..usd.carry_layer import read_layer_values

    p = check_input_file(path, "carry layer", expected="a carry layer (.carry.usda, from 'usdemo learn')")
    meta, prov, _, attrs = read_layer_values(p, META_KEY)

    def bad(msg: str) -> InputError:
        return InputError(msg, path=p)

    if not isinstance(meta, dict):
        raise bad(f"is not a carry layer: its customLayerData has no {META_KEY!r} dictionary "
                  "(write one with 'usdemo learn')")
    version = meta.get("formatVersion")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise bad(f"carry formatVersion must be a positive integer, got {version!r}")
    if version > FORMAT_VERSION:
        raise bad(f"carry format version {version} is newer than this usdemo reads (up to {FORMAT_VERSION})")
    if attrs is None or "joints" not in attrs or attrs["joints"][0] is None:
        raise bad(f"carry layer has no prim /{PRIM_NAME} with a 'joints' attribute")
    joints = tuple(str(j) for j in attrs["joints"][0])
    n = len(joints)

    def array(name: str, shape: tuple[int, ...]) -> np.ndarray:
        if name not in attrs or attrs[name][0] is None:
            raise bad(f"carry layer lacks {name!r}")
        flat = np.array(attrs[name][0], dtype=np.float64)
        if flat.size != int(np.prod(shape)):
            raise bad(f"carry value {name!r} holds {flat.size} numbers; expected shape {shape}")
        return flat.reshape(shape)

    try:
        keys = [(str(d["style"]), str(d["action"])) for d in meta.get("samples", []) or []]
        shapes = {"posture": (n, 4), "lean": (n, 4), "amplitude": (n, 1), "timing": (1, 1)}
        stacked = {part: array(f"samples:{part}", (len(keys), *shapes[part])) for part in PARTS} if keys else {}
        samples = {k: {part: stacked[part][i] for part in PARTS} for i, k in enumerate(keys)}
        pairs = {}
        for d in meta.get("pairs", []) or []:
            held = {k: float(d.get("heldOut", {}).get(k, math.nan)) for k in PARTS}
            m = PairMap(source=str(d["source"]), target=str(d["target"]), styles=tuple(d.get("styles", [])),
                        held_out=held)
            missing = [s_ for s_ in m.styles if (s_, m.source) not in samples or (s_, m.target) not in samples]
            if missing:
                raise bad(f"carry pair {m.source} -> {m.target} rests on style {missing[0]!r}, which has no samples")
            pairs[(m.source, m.target)] = m
        recog_meta = meta.get("recognition", []) or []
        recog: list[NeutralSignature] = []
        if recog_meta:
            k = len(recog_meta)
            sig, post = array("recognition:sigma", (k, n)), array("recognition:posture", (k, n, 4))
            recog = [NeutralSignature(action=str(r["action"]), session=str(r.get("session", "")),
                                      path=str(r.get("path", "")), sigma=sig[i], posture=post[i])
                     for i, r in enumerate(recog_meta)]
        params = dict(meta.get("params", {}))
        if meta.get("leftOut"):
            params["left_out"] = list(meta["leftOut"])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise bad(f"malformed carry layer: {type(exc).__name__}: {exc}") from None
    sources = tuple(dict(s) for s in (prov or {}).get("sources", []) or [])
    return CarryModel(joints=joints, neutral=str(meta.get("neutral", "")), actions=tuple(meta.get("actions", [])),
                      styles=tuple(meta.get("styles", [])), pairs=pairs, samples=samples, recognition=tuple(recog),
                      params=params,
                      sources=sources, format_version=version)


def is_carry_file(path: str | os.PathLike) -> bool:
    """True when ``path`` is a text USD layer whose metadata names a carry layer (cheap check)."""
    p = Path(path)
    if p.suffix.lower() not in LAYER_EXTENSIONS or not p.is_file():
        return False
    try:
        with open(p, "rb") as f:
            head = f.read(1 << 20)
    except OSError:
        return False
    if head.startswith(b"#usda"):
        return META_KEY.encode() in head
    try:
        from ..usd.carry_layer import read_layer_values
        return isinstance(read_layer_values(p, META_KEY)[0], dict)
    except Exception:  # not a layer usd can read: not ours
        return False
