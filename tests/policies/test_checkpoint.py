import json

import pytest
import torch

from clae_sdk.atomic import atomic_write
from clae_sdk.errors import ClaeError
from clae_sdk.plugins import get
from clae_sdk.policies.attention import AttentionNavPolicy, AttentionPolicyConfig
from clae_sdk.policies.checkpoint import load_policy, save_policy


def test_fused_activation_is_30d_and_registered_point_addresses_it():
    policy = AttentionNavPolicy()
    x = get("intervention_points", "fused").read(policy, torch.randn(3, 8, 40))
    assert x.shape == (3, 8, 30)


def test_roundtrip_keeps_outputs(tmp_path):
    torch.manual_seed(1)
    policy = AttentionNavPolicy()
    save_policy(policy, tmp_path / "ckpt")
    loaded = load_policy(tmp_path / "ckpt")
    obs = torch.randn(5, 40)
    assert torch.equal(loaded(obs), policy(obs))
    assert not any(p.requires_grad for p in loaded.parameters())


def test_wrong_architecture_shape_or_corrupt_file_fail_clearly(tmp_path):
    save_policy(AttentionNavPolicy(), tmp_path / "ckpt")
    cfg_path = tmp_path / "ckpt" / "config.json"
    cfg = json.loads(cfg_path.read_text())
    cfg_path.write_text(json.dumps({**cfg, "architecture": "mlp"}))
    with pytest.raises(ClaeError, match="field 'architecture' is 'mlp'"):
        load_policy(tmp_path / "ckpt")
    cfg_path.write_text(json.dumps({**cfg, "hidden": 16}))
    with pytest.raises(ClaeError, match=r"has shape \(10, 19\).*hidden=16"):
        load_policy(tmp_path / "ckpt")
    cfg_path.write_text(json.dumps(cfg))
    weights = tmp_path / "ckpt" / "policy.safetensors"
    raw = bytearray(weights.read_bytes())
    raw[-8:] = b"\x00" * 8
    weights.write_bytes(bytes(raw))
    with pytest.raises(ClaeError, match="do not match the sha256"):
        load_policy(tmp_path / "ckpt")
    weights.write_bytes(b"garbage")
    with pytest.raises(ClaeError, match="not a readable safetensors file"):
        load_policy(tmp_path / "ckpt")


def test_interrupted_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "state.txt"
    target.write_text("old")

    def crash(tmp):
        tmp.write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, crash)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["state.txt"]


def test_hidden_width_is_configurable():
    policy = AttentionNavPolicy(AttentionPolicyConfig(hidden=16))
    assert get("intervention_points", "fused").read(policy, torch.randn(2, 40)).shape == (2, 48)
