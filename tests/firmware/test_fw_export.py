"""``clae export firmware``: the header's contents, its source hash, and the bundles it
refuses (each with a message naming the file, the field and what is accepted)."""

from __future__ import annotations

import hashlib
import json
import re
import shutil

import numpy as np
import pytest
import torch
from fw_bundles import random_bundle

from clae_sdk.cli import main
from clae_sdk.errors import ClaeError
from clae_sdk.export import HEADER_NAME, export_firmware, load_bundle
from clae_sdk.export.c_arrays import c_float
from clae_sdk.export.host import FIRMWARE
from clae_sdk.export.limits import LIMITS
from clae_sdk.policies.checkpoint import SHIPPED_DIR


def _array(header: str, name: str) -> np.ndarray:
    body = re.search(rf"{name}\[\d+\] = \{{(.*?)\}};", header, re.S).group(1)
    return np.array([float(v.strip().rstrip("f")) for v in body.split(",")],
                    dtype=np.float32)


def test_header_holds_exact_weights_sizes_and_source_hash(tmp_path):
    bundle = random_bundle(tmp_path / "b")
    result = export_firmware(bundle, tmp_path / "out")
    header = result.path.read_text()
    assert result.path.name == HEADER_NAME
    assert f'#define CLAE_MODEL_SOURCE_SHA256 "{result.sha256}"' in header
    for label, sha in result.files:
        assert f"{sha}  {label}" in header
    for macro in ("HIDDEN 10", "FEED_FORWARD 128", "D_SAE 120", "NUM_LATENTS 4",
                  "NUM_PARAMS 8", "STEER_OBS_DIM 21", "STEER_HIDDEN 64", "HAS_STEER 1"):
        assert f"#define CLAE_MODEL_{macro}\n" in header
    loaded = load_bundle(bundle)
    ff = loaded.policy.feed_forward[0].weight  # [128, 30]: 32 blocks of [30 inputs][4 rows]
    np.testing.assert_array_equal(_array(header, "clae_w_ff_w"),
                                  ff.reshape(32, 4, 30).transpose(1, 2).reshape(-1).numpy())
    dec = loaded.sae.W_dec.T.detach()  # [30, 120] padded to 32 rows: 8 blocks
    dec = torch.cat([dec, torch.zeros(2, 120)]).reshape(8, 4, 120).transpose(1, 2)
    np.testing.assert_array_equal(_array(header, "clae_w_sae_dec_w"), dec.reshape(-1).numpy())
    head = _array(header, "clae_w_self0_w").reshape(3, 19, 4)  # 10 rows padded to 12
    np.testing.assert_array_equal(head[2, :, 2:], 0.0)
    labels = [label for label, _ in result.files]
    assert labels[:2] == ["<shipped>/base_policy/config.json",
                          "<shipped>/base_policy/policy.safetensors"]
    assert "steer/actor/actor.safetensors" in labels


def test_source_hash_covers_every_source(tmp_path):
    bundle = random_bundle(tmp_path / "b")
    first = export_firmware(bundle, tmp_path / "out").sha256
    digest = hashlib.sha256(b"clae-firmware-export-1")
    for path in load_bundle(bundle).sources:
        label = path.relative_to(bundle) if bundle in path.parents else \
            f"<shipped>/{path.parent.name}/{path.name}"
        digest.update(str(label).encode() + b"\0" + path.read_bytes())
    assert first == digest.hexdigest()
    record = bundle / "steer" / "steer_config.json"
    record.write_text(record.read_text() + " ")
    assert export_firmware(bundle, tmp_path / "out").sha256 != first


def test_base_policy_alone_is_a_bundle(tmp_path):
    header = export_firmware(SHIPPED_DIR, tmp_path).path.read_text()
    assert "#define CLAE_MODEL_HAS_STEER 0" in header
    assert "{&clae_weights_base, NULL, NULL, CLAE_MODEL_SOURCE_SHA256}" in header


def test_limits_agree_with_the_c_core():
    config = (FIRMWARE / "core" / "clae_config.h").read_text()
    defined = {m[0]: int(m[1]) for m in re.findall(r"#define (CLAE_MAX_\w+) (\d+)", config)}
    assert {name: defined[name] for name in LIMITS} == LIMITS


def _edit_json(path, **changes):
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data))


def _refused(bundle, *words):
    with pytest.raises(ClaeError) as info:
        export_firmware(bundle, bundle / "out")
    for word in words:
        assert word in str(info.value), str(info.value)
    assert not (bundle / "out" / HEADER_NAME).exists()


def test_refuses_an_sae_on_the_wrong_activation(tmp_path):
    from clae_sdk.sae import StandardSAE, StandardSAEConfig
    from clae_sdk.sae.io import save_sae

    bundle = random_bundle(tmp_path / "b")
    save_sae(StandardSAE(StandardSAEConfig(d_in=20, d_sae=120)), bundle / "sae")
    _refused(bundle, "cfg.json", "'d_in' is 20", "30")


def test_refuses_more_latents_than_the_core_holds(tmp_path):
    bundle = random_bundle(tmp_path / "b", d_sae=600, latents=(1, 2))
    _refused(bundle, "cfg.json", "'d_sae' is 600", "CLAE_MAX_D_SAE", "512")
    bundle = random_bundle(tmp_path / "c", latents=tuple(range(33)))
    _refused(bundle, "steer_config.json", "latents is 33", "CLAE_MAX_LATENTS")


@pytest.mark.parametrize("field,value,words", [
    ("behavior", "altitude_band", ["'behavior' is 'altitude_band'",
                                   "'velocity', 'formation', 'stealth'"]),
    ("edit", "fixed_scalar", ["'edit' is 'fixed_scalar'", "'affine', 'multiplicative'"]),
    ("splice", "blend", ["'splice' is 'blend'", "'error_preserving'"]),
    ("point", "head", ["'point' is 'head'", "'fused'"]),
    ("latents", [9, 13, 500, 6], ["index 500 out of range", "d_sae=120"]),
])
def test_refuses_what_the_core_cannot_run(tmp_path, field, value, words):
    bundle = random_bundle(tmp_path / "b")
    _edit_json(bundle / "steer" / "steer_config.json", **{field: value})
    if field == "latents":
        _edit_json(bundle / "probe.json", selected=value)
    _refused(bundle, "steer_config.json", *words)


def test_refuses_a_steering_policy_of_other_shapes(tmp_path):
    bundle = random_bundle(tmp_path / "b")
    other = random_bundle(tmp_path / "o", latents=(1, 2, 3))
    shutil.rmtree(bundle / "steer" / "actor")
    shutil.copytree(other / "steer" / "actor", bundle / "steer" / "actor")
    _refused(bundle, "actor/config.json", "'obs_dim' / 'action_dim' are 18 / 6", "21 / 8")


@pytest.mark.parametrize("behavior,macro,head_dim", [("formation", "CLAE_BEHAVIOR_FORMATION", 25),
                                                     ("stealth", "CLAE_BEHAVIOR_CAMERA", 18)])
def test_formation_and_stealth_bundles_export_with_their_heads(tmp_path, behavior, macro,
                                                               head_dim):
    bundle = random_bundle(tmp_path / "b", behavior=behavior)  # k = 4 affine: P = 8
    header = export_firmware(bundle, tmp_path / "out").path.read_text()
    assert f".behavior = {macro}," in header and f".head_dim = {head_dim}," in header
    assert f"#define CLAE_MODEL_STEER_OBS_DIM {head_dim + 4 + 8}\n" in header


def test_refuses_an_actor_trained_on_another_behaviors_head(tmp_path):
    bundle = random_bundle(tmp_path / "b")  # a velocity actor: 9 + 4 + 8 observations
    _edit_json(bundle / "steer" / "steer_config.json", behavior="formation")
    _refused(bundle, "actor/config.json", "'obs_dim' / 'action_dim' are 21 / 8",
             "behavior 'formation'", "37 / 8")


def test_refuses_a_probe_that_disagrees(tmp_path):
    bundle = random_bundle(tmp_path / "b")
    _edit_json(bundle / "probe.json", selected=[1, 2, 3, 4])
    _refused(bundle, "probe.json", "'selected'", "[9, 13, 82, 6]")


def test_refuses_other_sae_architectures(tmp_path):
    from clae_sdk.plugins import get
    from clae_sdk.sae.io import save_sae

    topk = get("sae_bases", "topk")
    bundle = random_bundle(tmp_path / "b")
    save_sae(topk(topk.config_class(d_in=30, d_sae=120)), bundle / "sae")
    _refused(bundle, "cfg.json", "'architecture' is 'topk'", "'standard'")


def test_refuses_non_finite_weights(tmp_path):
    from clae_sdk.sae.io import load_sae, save_sae

    bundle = random_bundle(tmp_path / "b")
    sae = load_sae(bundle / "sae")
    with torch.no_grad():
        sae.b_enc[3] = float("nan")
    save_sae(sae, bundle / "sae")
    _refused(bundle, "cfg.json", "'b_enc'", "non-finite")


def test_refuses_a_directory_that_is_no_bundle(tmp_path):
    _refused(tmp_path, "not a bundle", "policy/", "steer/steer_config.json")


def test_cli_writes_the_header_and_reports_errors_in_one_line(tmp_path, capsys):
    bundle = random_bundle(tmp_path / "b")
    assert main(["export", "firmware", "--bundle", str(bundle), "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / HEADER_NAME).is_file()
    assert "sha256" in capsys.readouterr().out
    _edit_json(bundle / "steer" / "steer_config.json", edit="nope")
    assert main(["export", "firmware", "--bundle", str(bundle), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "'edit' is 'nope'" in err


def _blocked(weight: torch.Tensor) -> np.ndarray:
    """[out, in] as the header stores it: blocks of 4 rows (zero padded), column by column."""
    out_rows, inputs = weight.shape
    blocks = -(-out_rows // 4)
    padded = torch.cat([weight, torch.zeros(4 * blocks - out_rows, inputs)])
    return padded.reshape(blocks, 4, inputs).transpose(1, 2).reshape(-1).numpy()


def test_error_preserving_header_holds_only_the_selected_latents(tmp_path):
    from fw_bundles import LAYOUT_LATENTS, VELOCITY_STEER, shipped_layout

    bundle = shipped_layout(tmp_path / "artifacts")["layout-velocity-clae"]
    header = export_firmware(bundle, tmp_path / "out").path.read_text()
    hidden, repeat = VELOCITY_STEER["hidden"], VELOCITY_STEER["action_repeat"]  # 96, 5
    for macro in ("D_SAE 120", "SAE_SELECTED_ONLY 1", "SAE_ENCODED 32", "NUM_LATENTS 32",
                  "NUM_PARAMS 64", "STEER_OBS_DIM 105", f"STEER_HIDDEN {hidden}",
                  f"ACTION_REPEAT {repeat}"):
        assert f"#define CLAE_MODEL_{macro}\n" in header
    sae = load_bundle(bundle).sae
    idx = list(LAYOUT_LATENTS)
    with torch.no_grad():
        np.testing.assert_array_equal(_array(header, "clae_w_sae_enc_w"),
                                      _blocked(sae.W_enc[:, idx].T))  # 30 x 32: 960 values
        np.testing.assert_array_equal(_array(header, "clae_w_sae_enc_b"), sae.b_enc[idx].numpy())
        np.testing.assert_array_equal(_array(header, "clae_w_sae_dec_w"),
                                      _blocked(sae.W_dec[idx].T))  # 32 x 30: 1024 (rows padded)
        np.testing.assert_array_equal(_array(header, "clae_w_sae_b_dec"), sae.b_dec.numpy())
    assert "clae_w_sae_dec_b" not in header and f".action_repeat = {repeat}," in header
    sizes = [int(n) for n in re.findall(r"clae_w_sae_\w+\[(\d+)\]", header)]
    assert sorted(sizes) == [30, 32, 960, 1024]  # nothing of d_sae = 120 latents


def test_reconstruction_header_holds_the_whole_sae(tmp_path):
    header = export_firmware(random_bundle(tmp_path / "b"), tmp_path / "out").path.read_text()
    assert "#define CLAE_MODEL_SAE_SELECTED_ONLY 0\n" in header
    assert "clae_w_sae_enc_w[3600]" in header and "clae_w_sae_dec_w[3840]" in header
    assert ".b_dec = clae_w_sae_dec_b," in header


def test_shipped_bundles_are_found_at_any_depth(tmp_path):
    from fw_bundles import shipped_layout, shipped_steering_bundles

    root = tmp_path / "artifacts"
    paths = shipped_layout(root)
    deeper = random_bundle(root / "a" / "b" / "c", seed=9)
    (root / "velocity" / "steer").mkdir()  # a steer/ without actor/ is no bundle
    assert shipped_steering_bundles(root) == sorted([*paths.values(), deeper])


def test_an_sae_shared_with_a_sibling_run_is_read_from_steer_config(tmp_path):
    from fw_bundles import VELOCITY_STEER, shipped_layout

    paths = shipped_layout(tmp_path / "artifacts")
    clae, multiplicative = paths["layout-velocity-clae"], paths["layout-velocity-multiplicative"]
    assert not (multiplicative / "sae").exists()
    loaded = load_bundle(multiplicative)
    assert loaded.sae_dir.resolve() == (clae / "sae").resolve()
    assert loaded.steer.action_repeat == VELOCITY_STEER["action_repeat"] > 1
    assert loaded.steer.edit == "multiplicative"
    result = export_firmware(multiplicative, tmp_path / "out")
    labels = [label for label, _ in result.files]
    assert "../clae/sae/cfg.json" in labels and "../clae/sae/sae_weights.safetensors" in labels
    header = result.path.read_text()
    ours = export_firmware(clae, tmp_path / "clae").path.read_text()
    for name in ("clae_w_sae_enc_w", "clae_w_sae_dec_w"):
        assert _array(header, name).tobytes() == _array(ours, name).tobytes()
    from clae_sdk.sae.io import load_sae, save_sae

    sae = load_sae(clae / "sae")  # the shared SAE is hashed too
    with torch.no_grad():
        sae.b_dec[0] += 1.0
    save_sae(sae, clae / "sae")
    assert export_firmware(multiplicative, tmp_path / "out").sha256 != result.sha256
    shutil.rmtree(clae / "sae")
    _refused(multiplicative, "steer_config.json", "field 'sae'", "'../../clae/sae'",
             "not a directory")


@pytest.mark.parametrize("value", [0, -1, 2.5, "10", True])
def test_refuses_a_bad_action_repeat(tmp_path, value):
    bundle = random_bundle(tmp_path / "b")
    _edit_json(bundle / "steer" / "steer_config.json", action_repeat=value)
    _refused(bundle, "steer_config.json", "'action_repeat'", "integer from 1")


def test_the_fade_is_exported_and_a_bad_one_refused(tmp_path):
    plain = export_firmware(random_bundle(tmp_path / "a"), tmp_path / "a_out")
    assert ".fade_near = 0.0f," in plain.path.read_text()
    bundle = random_bundle(tmp_path / "b", fade=(0.25, 0.6))
    header = export_firmware(bundle, tmp_path / "out").path.read_text()
    assert ".fade_near = 0.25f," in header and f".fade_far = {c_float(0.6)}," in header
    for value in ([0.6, 0.25], [0.25], "0.6"):
        _edit_json(bundle / "steer" / "steer_config.json", fade=value)
        _refused(bundle, "steer_config.json", "fade")


def test_error_preserving_sae_is_not_bound_by_the_latent_limit(tmp_path):
    bundle = random_bundle(tmp_path / "b", d_sae=600, latents=(1, 599),
                           splice="error_preserving")
    from clae_sdk.export.host import HostCore, build_host

    header = export_firmware(bundle, tmp_path / "out").path.read_text()
    assert "#define CLAE_MODEL_D_SAE 600\n" in header and "clae_w_sae_enc_w[120]" in header
    core = HostCore(build_host(tmp_path / "out", tmp_path / "build"))
    assert core.dims["check"] == 0 and core.dims["encoded"] == 2


def test_the_core_check_refuses_a_splice_that_disagrees_with_the_sae_layout(tmp_path):
    from clae_sdk.export.host import HostCore, build_host

    bundle = random_bundle(tmp_path / "b", splice="error_preserving", latents=(3, 5))
    path = export_firmware(bundle, tmp_path / "w").path
    assert HostCore(build_host(tmp_path / "w", tmp_path / "ok")).dims["check"] == 0
    text = path.read_text()
    path.write_text(text.replace(".splice = CLAE_SPLICE_ERROR_PRESERVING",
                                 ".splice = CLAE_SPLICE_RECONSTRUCTION"))
    assert HostCore(build_host(tmp_path / "w", tmp_path / "bad")).dims["check"] == -3
    path.write_text(text.replace(".action_repeat = 1,", ".action_repeat = 0,"))
    assert HostCore(build_host(tmp_path / "w", tmp_path / "zero")).dims["check"] == -3


def test_the_core_clamps_beta_logits_where_the_sdk_does():
    """``clae_config.h`` restates the Beta head's logit bound of ``steering/heads.py``."""
    import re
    from pathlib import Path

    from clae_sdk.steering.heads import BETA_LOGIT_LIMIT

    header = Path(__file__).resolve().parents[2] / "firmware" / "core" / "clae_config.h"
    found = re.search(r"#define CLAE_BETA_LOGIT_LIMIT ([0-9.]+)f", header.read_text())
    assert found and float(found.group(1)) == BETA_LOGIT_LIMIT
