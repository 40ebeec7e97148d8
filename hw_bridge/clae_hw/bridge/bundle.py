"""What the bridge needs of a bundle: its weights hash (as the firmware reports it), the
behavior its steering policy was trained for, the edit form and the selected latents.

The hash is the exporter's own (``clae_sdk.export.firmware.source_hashes``): the header's
``CLAE_MODEL_SOURCE_SHA256``; the firmware exposes its first 4 bytes as the read-only
uint32 param ``clae.wHash`` (big-endian: hex digest ``f543e12e...`` -> ``0xf543e12e``),
which the exporter's ``weights_hash`` computes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from clae_hw.bridge.errors import BridgeError
from clae_sdk.errors import ClaeError


@dataclass(frozen=True)
class BundleInfo:
    """A checked bundle's identity and steering layout."""

    path: Path
    sha256: str                 # CLAE_MODEL_SOURCE_SHA256 of the exported header
    weights_hash: int           # what clae.wHash must read (the exporter's weights_hash)
    behavior: str | None        # None: a base-policy-only bundle
    edit: str | None            # affine | multiplicative
    latents: tuple[int, ...]    # selected latent indices, in the actor's order

    def edit_layout(self, logged: int) -> tuple[list[int], list[int]]:
        """Indices into the ``logged`` edit-param log variables of the gains and of the
        offsets the app logs (:func:`logged_edit_sources`)."""
        k = len(self.latents)
        sources = logged_edit_sources(k, self.edit, logged)
        return ([slot for slot, i in enumerate(sources) if i < k],
                [slot for slot, i in enumerate(sources) if i >= k])


def logged_edit_sources(num_latents: int, edit: str, logged: int) -> list[int]:
    """Which edit param each of the app's ``logged`` edit-param log variables holds
    (``firmware/app/src/clae_app_main.c``): for affine (``[m_1..m_K, c_1..c_K]``) the gains,
    then the offsets, of the first ``min(K, logged // 2)`` latents; for multiplicative the
    first gains; nothing for another edit form."""
    if edit == "affine":
        shown = min(num_latents, logged // 2)
        return [*range(shown), *range(num_latents, num_latents + shown)]
    if edit == "multiplicative":
        return list(range(min(num_latents, logged)))
    return []


def _stamp(path: Path) -> tuple:
    """Names, sizes and mtimes of every file under ``path`` (the cache key)."""
    return tuple(sorted((str(p), p.stat().st_size, p.stat().st_mtime_ns)
                        for p in path.rglob("*") if p.is_file()))


@functools.lru_cache(maxsize=16)
def _load(path: str, stamp: tuple) -> BundleInfo:
    from clae_sdk.export.bundle import load_bundle
    from clae_sdk.export.checks import check_bundle
    from clae_sdk.export.firmware import source_hashes, weights_hash

    bundle = load_bundle(path)
    check_bundle(bundle)  # the exporter refuses what the core cannot run: so does the bridge
    digest, _ = source_hashes(bundle)
    steer = bundle.steer
    return BundleInfo(path=Path(path), sha256=digest, weights_hash=weights_hash(digest),
                      behavior=steer.behavior if steer else None,
                      edit=steer.edit if steer else None,
                      latents=tuple(steer.latents) if steer else ())


def load_bundle_info(path: Path | str) -> BundleInfo:
    """Load and check ``path`` with the exporter (errors name the file at fault)."""
    path = Path(path)
    if not path.is_dir():
        raise BridgeError(f"bundle {path}: not a directory")
    try:
        return _load(str(path.resolve()), _stamp(path))
    except ClaeError as exc:
        raise BridgeError(f"bundle {path}: {exc}") from None
