"""Fuzz harnesses for every parser usdemo has, shared by the suite (tests/test_fuzz.py, a few
seconds each) and ``python benchmarks/fuzz.py --minutes N`` (long runs). Not a test module.

Each :class:`Target` reads one kind of file: BVH and USD text through the readers (a clip that
reads is also written as a UsdSkel layer, as ``usdemo convert`` does), component files, job
files (validated and planned), case files and joint maps. Inputs are the target's seed files
(the shared data under ``USDEMO_DATA`` where it has that kind of file, plus small files built
here) mutated by :func:`mutated`, a hypothesis strategy: bytes replaced, ranges deleted or
repeated, the file truncated, tokens replaced by hostile ones (5,000-digit numbers, ``1e39``,
``nan``, NUL, lone CRs, deep brackets, names over 255 bytes).

:func:`check` runs one input and returns None when usdemo behaved, else a *failure*: an
exception that is not a :class:`usdemo.errors.UsdemoError`, an error message over several lines
or not naming the file, a Python warning other than usdemo's own (numpy's "overflow
encountered"), an input that runs over :data:`HANG_SECONDS` or allocates over its budget.
"""
from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
import tracemalloc
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import strategies as st

from usdemo.errors import UsdemoError, UsdemoWarning

REPO = Path(__file__).resolve().parents[1]
#: an input running longer than this is a hang
HANG_SECONDS = 10.0
#: allocation budget: 6x the float64 size of the numbers an input can hold (at most one per two
#: bytes), with a floor for the parsers' fixed costs
BUDGET_FLOOR = 64 << 20
SEED_LIMIT = 256 << 10  # larger shared files are left out: mutating them is slow

INTERESTING = [
    b"1" * 5000, b"9" * 400, b"1e39", b"-1e39", b"1e400", b"-1e-400", b"1e308", b"nan", b"-inf", b"inf",
    b"\0", b"\r", b"\r\n", b"\n", b"{", b"}", b"[", b"]", b"[" * 2000, b"{" * 2000, b"(" * 2000, b'"',
    b"'", b"\\", b"\xff\xfe", b"\xc3", b"\xe9t\xe9", b"-", b"+", b"0", b"-0", b"0.0", b"2147483648",
    b"-2147483649", b"18446744073709551616", b"a" * 300, b" " * 500, b"\t", b"#", b"=", b":", b",", b".",
    b"..", b"../..", b"/", b"@", b"<", b">", b"</", b"{x.__doc__}", b"{intensity:>2000000000}", b"%",
    b"End Site", b"JOINT", b"CHANNELS", b"OFFSET", b"MOTION", b"Frames:", b"uniform", b"token[]",
    b"string[]", b"matrix4d[]", b"def", b"over", b"true", b"false", b"[[apply]]", b"[components.x]",
]


# -- mutation ------------------------------------------------------------------------------
_TOKEN = re.compile(rb"[^\s{}\[\]()=,:\"']+")


@st.composite
def mutated(draw, seeds: list[bytes]) -> bytes:
    """A seed with 1-4 mutations."""
    data = bytearray(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, 4))):
        n = len(data)
        op = draw(st.sampled_from(("byte", "delete", "repeat", "insert", "token", "truncate")))
        at = draw(st.integers(0, max(0, n - 1))) if n else 0
        if op == "byte" and n:
            data[at] = draw(st.integers(0, 255))
        elif op == "delete" and n:
            data[at:at + draw(st.integers(1, 64))] = b""
        elif op == "repeat" and n:
            chunk = data[at:at + draw(st.integers(1, 256))]
            data[at:at] = chunk * draw(st.integers(1, 64))
        elif op == "insert":
            data[at:at] = draw(st.sampled_from(INTERESTING))
        elif op == "token" and n:
            m = _TOKEN.search(bytes(data), at) or _TOKEN.search(bytes(data))
            if m:
                data[m.start():m.end()] = draw(st.sampled_from(INTERESTING))
        elif op == "truncate":
            del data[at:]
    return bytes(data)


# -- targets -------------------------------------------------------------------------------
@dataclass
class Target:
    name: str
    suffix: str
    seeds: Callable[[Path], list[bytes]]     # (work dir) -> seed file contents
    run: Callable[[Path, Path], None]        # (input file, work dir) -> parse it
    needs_data: bool = False                 # its seeds come from USDEMO_DATA only
    _seed_cache: list[bytes] = field(default_factory=list, repr=False)

    def seed_files(self, work: Path) -> list[bytes]:
        if not self._seed_cache:
            self._seed_cache.extend(s for s in self.seeds(work) if s)
        return self._seed_cache


def shared_data() -> Path | None:
    raw = os.environ.get("USDEMO_DATA")
    return Path(raw) if raw else None


def _shared(pattern: str) -> list[bytes]:
    root = shared_data()
    if root is None:
        return []
    files = sorted(p for p in root.glob(pattern) if p.is_file() and p.stat().st_size <= SEED_LIMIT)
    return [p.read_bytes() for p in files]


def _sample_bvh() -> bytes:
    sys.path.insert(0, str(REPO / "tests"))
    import tempfile

    from batch_support import write_bvh
    from usdemo import samples
    with tempfile.TemporaryDirectory() as d:
        p = write_bvh(samples.neutral_walk(n_cycles=0.5), Path(d) / "walk.bvh")
        return p.read_bytes()


def _sample_usda(work: Path) -> bytes:
    from usdemo import samples
    from usdemo.api import write_clip
    p = write_clip(samples.neutral_walk(n_cycles=0.5), work / "seed-walk.usda", force=True)
    return p.read_bytes()


def _write_clip_after(clip, work: Path) -> None:
    from usdemo.api import write_clip
    write_clip(clip, work / "out.usda", force=True)


def _run_bvh(path: Path, work: Path) -> None:
    from usdemo.api import read_clip
    _write_clip_after(read_clip(path, "bvh"), work)


def _run_usd(path: Path, work: Path) -> None:
    from usdemo.api import read_clip
    _write_clip_after(read_clip(path, "usdskel"), work)


def _component_seeds(work: Path) -> list[bytes]:
    from usdemo import samples
    from usdemo.api import extract, save_component
    comp = extract(samples.neutral_walk(n_cycles=1.0), samples.tired_walk(n_cycles=1.0))
    out = [save_component(comp, work / "seed.emotion.usda", force=True).read_bytes()]
    root = shared_data()
    if root is not None:
        from usdemo.api import read_clip
        b = read_clip(root / "bvh-quirks" / "bandai__dataset-1_dash_normal_001.bvh")
        comp = extract(b, b)
        out.append(save_component(comp, work / "seed2.emotion.usda", force=True).read_bytes())
    return out


def _run_component(path: Path, work: Path) -> None:
    from usdemo.api import load_component
    load_component(path)


def _job_tree(work: Path) -> Path:
    tree = work / "jobtree"
    if not (tree / "data").is_dir():
        sys.path.insert(0, str(REPO / "tests"))
        from batch_support import synthetic_tree
        synthetic_tree(tree, run_cycles=0.5)
        (tree / "maps").mkdir(exist_ok=True)
        (tree / "maps" / "m.json").write_text('{"Hips": "Hips"}')
    return tree


def _job_seeds(work: Path) -> list[bytes]:
    _job_tree(work)
    sys.path.insert(0, str(REPO / "tests"))
    from batch_support import JOB
    seeds = [JOB.replace("INTENSITIES", "[0.5, 1.0]").encode()]
    seeds.append(b'version = 1\n[defaults]\njoint_map = "maps/m.json"\nparams = { }\n[output]\ndir = "o"\n'
                 b'component = "c/{component}-{neutral}.emotion.usda"\n'
                 b'application = "{target_dir}/{component}_{target}_{intensity:+06.2f}.usda"\n'
                 b'[components.a]\nneutral = "data/walk_neutral.usda"\nemotional = "data/walk_tired.usda"\n'
                 b'[[apply]]\ncomponents = ["a"]\ntargets = "data/**/*.usda"\nintensities = 0.5\nover = true\n')
    return seeds


def _run_job(path: Path, work: Path) -> None:
    from usdemo.batch.jobfile import load_job
    from usdemo.batch.plan import build_plan
    tree = _job_tree(work)
    job_path = tree / "fuzz-job.toml"
    job_path.write_bytes(path.read_bytes())
    build_plan(load_job(job_path))


def _case_seeds(work: Path) -> list[bytes]:
    out = []
    for p in sorted((REPO / "benchmarks" / "cases").glob("*.toml")):
        text = p.read_bytes()
        out.append(text[:6000])  # the header and the first cases: mutations reach every key sooner
    out.append(b"data_root = '.'\n[defaults]\nintensity = 1.0\n[[case]]\nname = 'a'\nrelation = 'same'\n"
               b"split = 'tune'\nB = 'b.bvh'\nE = 'e.bvh'\nT = 't.bvh'\nG = ['g1.bvh', 'g2.bvh']\n"
               b"params = { variance-bbox = { box_trim = 0.05 } }\n")
    return out


def _run_case(path: Path, work: Path) -> None:
    from usdemo.evaluate.cases import load_cases
    load_cases(path, check_files=False)


def _map_seeds(work: Path) -> list[bytes]:
    return [b'{"Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine"}',
            b'{"emotional": {"Hips": "hip"}, "target": {"Hips": "pelvis", "LeftLeg": "l_leg"}}',
            b'{}']


def _run_map(path: Path, work: Path) -> None:
    from usdemo.joint_map import load_joint_map
    load_joint_map(path)


TARGETS: dict[str, Target] = {t.name: t for t in [
    Target("bvh", ".bvh", lambda w: _shared("bvh-quirks/*.bvh") + [_sample_bvh()], _run_bvh),
    Target("usd", ".usda", lambda w: _shared("usdskel/**/*.usda") + [_sample_usda(w)], _run_usd),
    Target("component", ".emotion.usda", _component_seeds, _run_component),
    Target("job", ".toml", _job_seeds, _run_job),
    Target("case", ".toml", _case_seeds, _run_case),
    Target("joint_map", ".json", _map_seeds, _run_map),
]}


# -- running one input ---------------------------------------------------------------------
class Hang(BaseException):
    """Raised in the main thread when an input runs past HANG_SECONDS."""


@contextlib.contextmanager
def _alarm(seconds: float):
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def ring(signum, frame):  # noqa: ANN001
        raise Hang()

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def budget(data: bytes) -> int:
    """Bytes an input may allocate: 6x the float64 size of len/2 numbers, at least the floor."""
    return max(BUDGET_FLOOR, 6 * 8 * (len(data) // 2))


def _where(exc: BaseException) -> str:
    """``file:line`` of the innermost usdemo frame of a traceback (else the innermost frame)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "usdemo" in f.filename and "fuzz_targets" not in f.filename]
    f = (ours or frames or [None])[-1]
    if f is None:
        return "?"
    return f"{Path(f.filename).name}:{f.lineno}"


def check(target: Target, data: bytes, work: Path, *, measure: bool = False) -> str | None:
    """Run ``data`` through ``target``; None if usdemo behaved, else the failure's signature
    (stable for one defect: kind, exception type, where it was raised)."""
    path = work / f"input{target.suffix}"
    path.write_bytes(data)
    if measure:
        tracemalloc.start()
    try:
        with warnings.catch_warnings(record=True) as caught, _alarm(HANG_SECONDS):
            warnings.simplefilter("always")
            try:
                target.run(path, work)
            except UsdemoError as exc:
                text = str(exc)
                if "\n" in text or "\r" in text:
                    return f"multi-line message: {type(exc).__name__} at {_where(exc)}"
                if len(text) > len(exc.location()) + 320:
                    return f"message over 300 characters: {type(exc).__name__} at {_where(exc)}"
                if exc.path is None and path.name not in text:
                    return f"message naming no file: {type(exc).__name__} at {_where(exc)}"
            except Hang:
                return "hang"
            except RecursionError as exc:
                return f"uncaught RecursionError at {_where(exc)}"
            except Exception as exc:  # noqa: BLE001 - the failure being looked for
                return f"uncaught {type(exc).__name__} at {_where(exc)}"
        stray = [w for w in caught if not issubclass(w.category, UsdemoWarning)]
        if stray:
            w = stray[0]
            return f"warning {w.category.__name__}: {str(w.message)[:60]} at {Path(w.filename).name}:{w.lineno}"
        if measure:
            peak = tracemalloc.get_traced_memory()[1]
            if peak > budget(data):
                return "allocation over budget"
        return None
    finally:
        if measure:
            tracemalloc.stop()
