"""The files a USD file's stage is made of: its layer stack and everything it composes.

:func:`composed_files` lists the real paths of the layer itself, its sublayers, references and
payloads (recursively, as ``UsdUtils.ComputeAllDependencies`` finds them without composing a
stage) and the asset files they name (textures, ...; a file inside a ``.usdz`` counts as the
package). A command that replaces an output with ``--force`` refuses an output among them:
overwriting a layer its input composes would destroy the input (an override layer that
sublayers ``asset.usda``, written over ``asset.usda``, loses every mesh of the asset).
"""
from __future__ import annotations

import functools
import os

from pxr import Ar, UsdUtils

from .opening import captured_stderr


def composed_files(path: str | os.PathLike) -> list[str]:
    """Real paths of the USD file at ``path`` and every file its stage depends on (itself first).

    A file USD cannot open lists only itself: the reader reports what is wrong with it. The
    answer is remembered while the file is unchanged (a batch worker asks once per item).
    """
    own = os.path.realpath(path)
    try:
        st = os.stat(own)
    except OSError:
        return [own]
    return list(_composed(own, st.st_mtime_ns, st.st_size, st.st_ino))


@functools.lru_cache(maxsize=64)
def _composed(own: str, mtime_ns: int, size: int, inode: int) -> tuple[str, ...]:
    # the signature is part of the key only; a change to a file the layer composes is not
    # seen until the layer itself changes, which is enough to refuse overwriting a layer
    found = [own]
    with captured_stderr():
        try:
            layers, assets, _unresolved = UsdUtils.ComputeAllDependencies(own)
        except Exception:  # noqa: BLE001 - a broken layer: the read that follows says why
            return tuple(found)
    for name in [layer.realPath for layer in layers] + list(assets):
        if not name:
            continue
        outer = Ar.SplitPackageRelativePathOuter(name)[0] if name.endswith("]") else name
        real = os.path.realpath(outer)
        if real not in found:
            found.append(real)
    return tuple(found)
