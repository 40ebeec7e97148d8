"""``clae export firmware``: a C header of ``static const float`` weights for the core.

The header (``clae_weights.h``) defines one ``clae_model_t`` named ``clae_weights_model``
(the structs of ``firmware/core/clae_model.h``), the sizes as ``CLAE_MODEL_*`` macros, and
``CLAE_MODEL_SOURCE_SHA256``: SHA-256 over every source file's name relative to the bundle
and its bytes, in the order the header lists them (each file's own hash is listed too).
Layer weights are stored in blocks of 4 output rows, column by column (the layout
``clae_model.h`` describes); the SAE's encoder and decoder are the layers ``W_enc^T`` and
``W_dec^T``. For the error-preserving splice only the steering policy's k latents ``S`` are
written (``W_enc[:, S]^T`` with ``b_enc[S]``, ``W_dec[S]^T`` without bias, in the order of
``latents``): ``x + D(l') - D(l)`` changes only through them; the reconstruction splice
needs the whole SAE.

Source labels are paths relative to the bundle (``../clae/sae/cfg.json`` for an SAE
shared with a sibling run), or ``<shipped>/...`` for the shipped base policy.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import torch

from clae_sdk.atomic import atomic_write_text
from clae_sdk.export.bundle import FirmwareBundle, load_bundle
from clae_sdk.export.c_arrays import c_float, float_array, index_array
from clae_sdk.export.checks import check_bundle
from clae_sdk.export.limits import BEHAVIORS, EDIT_FORMS, HEADS, SPLICES

HEADER_NAME = "clae_weights.h"
FORMAT = "clae-firmware-export-1"


def _label(path: Path, root: Path) -> str:
    from clae_sdk.policies.checkpoint import SHIPPED_DIR

    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        pass
    if path.resolve().parent == SHIPPED_DIR.resolve():  # the shipped base policy
        return f"<shipped>/{path.parent.name}/{path.name}"
    # elsewhere (an SAE shared with a sibling run): relative to the bundle all the same
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(root))).as_posix()


def source_hashes(bundle: FirmwareBundle) -> tuple[str, list[tuple[str, str]]]:
    """The combined hash and ``(label, sha256)`` of every source file."""
    total = hashlib.sha256(FORMAT.encode())
    files = []
    for path in bundle.sources:
        data = path.read_bytes()
        label = _label(path, bundle.root)
        total.update(label.encode() + b"\0" + data)
        files.append((label, hashlib.sha256(data).hexdigest()))
    return total.hexdigest(), files


def weights_hash(sha256_hex: str) -> int:
    """The firmware app's read-only param ``clae.wHash`` for a source hash: its first 4
    bytes as an unsigned big-endian integer (``clae hw deploy`` compares the two)."""
    return int(sha256_hex[:8], 16)


class _Writer:
    """Collects arrays and returns C expressions pointing at them."""

    def __init__(self) -> None:
        self.parts: list[str] = []

    def floats(self, name: str, values: torch.Tensor) -> str:
        self.parts.append(float_array(f"clae_w_{name}", values))
        return f"clae_w_{name}"

    def matrix(self, name: str, weight: torch.Tensor, bias: torch.Tensor | None) -> str:
        """A ``clae_linear_t`` of ``weight [out, in]`` in 4-row blocks (clae_model.h)."""
        out_rows, inputs = weight.shape
        w = self.floats(f"{name}_w", blocked(weight))
        b = self.floats(f"{name}_b", bias) if bias is not None else "NULL"
        return f"{{{inputs}, {out_rows}, {w}, {b}}}"

    def linear(self, name: str, layer: torch.nn.Linear) -> str:
        return self.matrix(name, layer.weight, layer.bias)


def blocked(weight: torch.Tensor) -> torch.Tensor:
    """``[out, in]`` as blocks of 4 rows, column by column: ``[ceil(out / 4), in, 4]``."""
    out_rows, inputs = weight.shape
    padded = torch.zeros(-(-out_rows // 4) * 4, inputs, dtype=weight.dtype)
    padded[:out_rows] = weight
    return padded.reshape(-1, 4, inputs).transpose(1, 2).contiguous()


def _base(out: _Writer, policy) -> str:
    def enc(name: str, seq) -> str:
        return f"{{{out.linear(f'{name}0', seq[0])}, {out.linear(f'{name}1', seq[2])}}}"

    att = policy.attention
    fields = {
        "hidden": str(policy.cfg.hidden), "feed_forward": str(policy.cfg.feed_forward),
        "obs_mean": out.floats("obs_mean", policy.obs_mean),
        "obs_scale": out.floats("obs_scale", policy.obs_scale),
        "self_enc": enc("self", policy.self_encoder),
        "neighbor_enc": enc("neighbor", policy.neighbor_encoder),
        "obstacle_enc": enc("obstacle", policy.obstacle_encoder),
        "wq": out.linear("wq", att.q), "wk": out.linear("wk", att.k),
        "wv": out.linear("wv", att.v),
        "norm_w": out.floats("norm_w", att.norm.weight),
        "norm_b": out.floats("norm_b", att.norm.bias),
        "norm_eps": c_float(att.norm.eps), "att_scale": c_float(att.scale),
        "feed_forward_layer": out.linear("ff", policy.feed_forward[0]),
        "head": out.linear("head", policy.head),
    }
    return _struct("clae_base_model_t", "clae_weights_base", fields)


def _sae(out: _Writer, bundle: FirmwareBundle) -> str:
    sae, steer = bundle.sae, bundle.steer
    fields = {"d_in": str(sae.cfg.d_in), "d_sae": str(sae.cfg.d_sae),
              "apply_b_dec_to_input": "1" if sae.cfg.apply_b_dec_to_input else "0"}
    if selected_only(bundle):
        idx = torch.tensor(steer.latents, dtype=torch.long)
        fields.update(selected_only="1", b_dec=out.floats("sae_b_dec", sae.b_dec),
                      enc=out.matrix("sae_enc", sae.W_enc[:, idx].T, sae.b_enc[idx]),
                      dec=out.matrix("sae_dec", sae.W_dec[idx].T, None))
    else:
        fields.update(selected_only="0", b_dec="clae_w_sae_dec_b",
                      enc=out.matrix("sae_enc", sae.W_enc.T, sae.b_enc),
                      dec=out.matrix("sae_dec", sae.W_dec.T, sae.b_dec))
    return _struct("clae_sae_model_t", "clae_weights_sae", fields)


def selected_only(bundle: FirmwareBundle) -> bool:
    """Whether the header holds only the selected latents (the error-preserving splice)."""
    return bundle.steer is not None and bundle.steer.splice == "error_preserving"


def _steer(out: _Writer, bundle: FirmwareBundle) -> str:
    from clae_sdk.plugins import get

    steer = bundle.steer
    actor, k = steer.actor, len(steer.latents)
    form = get("edit_forms", steer.edit)
    low, high = form.bounds(k)
    behavior, head_dim = BEHAVIORS[steer.behavior]
    fade = (steer.fade.near, steer.fade.far) if steer.fade else (0.0, 0.0)  # (0, 0): none
    head = actor.head.logits if steer.actor.head_name == "beta" else actor.head.mean
    out.parts.append(index_array("clae_w_latents", steer.latents))
    fields = {
        "behavior": behavior, "edit_form": EDIT_FORMS[steer.edit],
        "splice": SPLICES[steer.splice], "head_type": HEADS[actor.head_name],
        "head_dim": str(head_dim), "num_latents": str(k),
        "num_params": str(form.num_params(k)), "obs_dim": str(actor.obs_dim),
        "action_repeat": str(steer.action_repeat),
        "fade_near": c_float(fade[0]), "fade_far": c_float(fade[1]),
        "latents": "clae_w_latents",
        "edit_low": out.floats("edit_low", low), "edit_high": out.floats("edit_high", high),
        "identity": out.floats("identity", form.identity(k)),
        "action_low": out.floats("action_low", actor.head.low),
        "action_high": out.floats("action_high", actor.head.high),
        **_steer_norm(out, actor),
        "layer": f"{{{out.linear('steer0', actor.actor[0])}, "
                 f"{out.linear('steer1', actor.actor[2])}}}",
        "out": out.linear("steer_out", head),
    }
    return _struct("clae_steer_model_t", "clae_weights_steer", fields)


def _steer_norm(out: _Writer, actor) -> dict[str, str]:
    """The actor's running observation norm (none for actors saved without one)."""
    norm = getattr(actor, "obs_norm", None)
    if norm is None:
        return {"norm_mean": "NULL", "norm_std": "NULL", "norm_clip": "0.0f"}
    from clae_sdk.steering.obs_norm import NORM_EPS

    return {"norm_mean": out.floats("steer_norm_mean", norm.mean),
            "norm_std": out.floats("steer_norm_std", torch.sqrt(norm.var + NORM_EPS)),
            "norm_clip": c_float(norm.clip)}


def _struct(ctype: str, name: str, fields: dict[str, str]) -> str:
    body = "".join(f"    .{key} = {value},\n" for key, value in fields.items())
    return f"static const {ctype} {name} = {{\n{body}}};\n"


def _sizes(bundle: FirmwareBundle) -> dict[str, int]:
    cfg = bundle.policy.cfg
    sizes = {"HIDDEN": cfg.hidden, "FEED_FORWARD": cfg.feed_forward, "FUSED": 3 * cfg.hidden,
             "HAS_SAE": int(bundle.sae is not None), "HAS_STEER": int(bundle.steer is not None)}
    if bundle.sae is not None:
        sizes["D_SAE"] = bundle.sae.cfg.d_sae
        sizes["SAE_SELECTED_ONLY"] = int(selected_only(bundle))
        sizes["SAE_ENCODED"] = (len(bundle.steer.latents) if selected_only(bundle)
                                else bundle.sae.cfg.d_sae)
    if bundle.steer is not None:
        actor = bundle.steer.actor
        sizes.update(NUM_LATENTS=len(bundle.steer.latents), NUM_PARAMS=actor.action_dim,
                     STEER_OBS_DIM=actor.obs_dim, STEER_HIDDEN=actor.hidden,
                     ACTION_REPEAT=bundle.steer.action_repeat)
    return sizes


def firmware_header(bundle: FirmwareBundle) -> str:
    """The generated header text for a checked bundle."""
    return _header(bundle)[0]


@torch.no_grad()
def _header(bundle: FirmwareBundle) -> tuple[str, str, list[tuple[str, str]]]:
    """The header text, and the combined hash and source files it lists."""
    check_bundle(bundle)
    digest, files = source_hashes(bundle)
    out = _Writer()
    structs = [_base(out, bundle.policy)]
    sae = steer = "NULL"
    if bundle.sae is not None:
        structs.append(_sae(out, bundle))
        sae = "&clae_weights_sae"
    if bundle.steer is not None:
        structs.append(_steer(out, bundle))
        steer = "&clae_weights_steer"
    listing = "".join(f" *   {sha}  {label}\n" for label, sha in files)
    macros = "".join(f"#define CLAE_MODEL_{key} {value}\n" for key, value in
                     _sizes(bundle).items())
    text = (
        f"/* Generated by `clae export firmware` ({FORMAT}); do not edit.\n"
        f" * Bundle: {bundle.root}\n * Sources (sha256):\n{listing} */\n"
        "#ifndef CLAE_WEIGHTS_H\n#define CLAE_WEIGHTS_H\n\n"
        "#include <stddef.h>\n#include <stdint.h>\n\n#include \"clae_model.h\"\n\n"
        f"#define CLAE_MODEL_SOURCE_SHA256 \"{digest}\"\n{macros}\n"
        + "\n".join(out.parts) + "\n" + "\n".join(structs)
        + "\nstatic const clae_model_t clae_weights_model = "
        f"{{&clae_weights_base, {sae}, {steer}, CLAE_MODEL_SOURCE_SHA256}};\n\n"
        "#endif\n"
    )
    return text, digest, files


@dataclass(frozen=True)
class ExportResult:
    """Where the header went, the combined source hash and the source files."""

    path: Path
    sha256: str
    files: list[tuple[str, str]]


def export_firmware(bundle: str | Path, out: str | Path) -> ExportResult:
    """Check ``bundle`` and write ``out/clae_weights.h``."""
    text, digest, files = _header(load_bundle(bundle))
    path = atomic_write_text(Path(out) / HEADER_NAME, text)
    return ExportResult(path, digest, files)
