import json

import pytest
import torch
from helpers import planted_dictionary

from clae_sdk.errors import ClaeError, UnknownNameError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.policies.attention import AttentionNavPolicy
from clae_sdk.sae import SAETrainConfig, StandardSAE, StandardSAEConfig, load_sae, save_sae
from clae_sdk.sae.metrics import dead_latents, explained_variance, l0, spliced_action_error
from clae_sdk.sae.training import train_sae


@pytest.fixture(scope="module")
def trained():
    x, directions, _ = planted_dictionary()
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=64, l1_coefficient=0.1))
    history = train_sae(sae, x, SAETrainConfig(steps=3000, batch_size=512, lr=3e-3,
                                               l1_warm_up_steps=300), progress=False)
    return sae, x, directions, history


def test_recovers_planted_dictionary(trained):
    sae, x, directions, _ = trained
    assert explained_variance(sae, x) >= 0.98
    cos = (directions @ sae.W_dec.T).max(dim=1).values  # decoder rows are unit norm
    assert (cos >= 0.9).float().mean() >= 0.8
    assert 2.0 <= l0(sae, x) <= 16.0  # sparse: three directions are active per sample


def test_decoder_norm_folded_without_changing_outputs(trained):
    sae, x, _, _ = trained
    assert torch.allclose(sae.W_dec.norm(dim=1), torch.ones(64), atol=1e-5)
    before = sae(x[:100])
    clone = StandardSAE(sae.cfg)
    clone.load_state_dict(sae.state_dict())
    with torch.no_grad():  # same outputs, decoder rows of norm 3
        clone.W_dec *= 3.0
        clone.W_enc /= 3.0
        clone.b_enc /= 3.0
    assert torch.allclose(clone(x[:100]), before, atol=1e-5)
    clone.fold_W_dec_norm()
    assert torch.allclose(clone.W_dec.norm(dim=1), torch.ones(64), atol=1e-5)
    assert torch.allclose(clone(x[:100]), before, atol=1e-5)


def test_training_log_counts_dead_latents(trained):
    _, _, _, history = trained
    assert history[-1]["loss"] < history[0]["loss"]
    assert {"mse", "l1", "dead_latents", "l1_scale"} <= set(history[-1])
    assert history[0]["l1_scale"] < 1.0 == history[-1]["l1_scale"]


def test_dead_latents_metric():
    sae = StandardSAE(StandardSAEConfig(d_in=4, d_sae=3))
    with torch.no_grad():
        sae.W_enc.copy_(torch.tensor([[1.0, 0, -1], [0, 0, 0], [0, 0, 0], [0, 0, 0]]))
        sae.b_enc.zero_()
        sae.b_dec.zero_()
    x = torch.tensor([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])
    assert dead_latents(sae, x) == 2


def test_save_load_roundtrip(tmp_path, trained):
    sae = trained[0]
    save_sae(sae, tmp_path / "sae")
    cfg = json.loads((tmp_path / "sae" / "cfg.json").read_text())
    assert cfg["architecture"] == "standard" and cfg["d_sae"] == 64
    loaded = load_sae(tmp_path / "sae")
    x = torch.randn(10, 30)
    assert torch.equal(loaded(x), sae(x))


def test_load_rejects_wrong_shape_and_architecture(tmp_path, trained):
    save_sae(trained[0], tmp_path / "sae")
    cfg_path = tmp_path / "sae" / "cfg.json"
    cfg = json.loads(cfg_path.read_text())
    cfg_path.write_text(json.dumps({**cfg, "d_sae": 32}))
    with pytest.raises(ClaeError, match=r"tensor 'W_dec' has shape \(64, 30\).*d_sae=32"):
        load_sae(tmp_path / "sae")
    cfg_path.write_text(json.dumps({**cfg, "architecture": "gated"}))
    with pytest.raises(UnknownNameError,
                       match="unknown SAE basis 'gated'; available: .*standard"):
        load_sae(tmp_path / "sae")
    cfg_path.write_text(json.dumps({k: v for k, v in cfg.items() if k != "architecture"}))
    with pytest.raises(ClaeError, match="missing field 'architecture'"):
        load_sae(tmp_path / "sae")
    cfg_path.write_text(json.dumps({**cfg, "l1_coeff": 1.0}))
    with pytest.raises(ClaeError, match="unknown field.*l1_coeff"):
        load_sae(tmp_path / "sae")
    (tmp_path / "sae" / "sae_weights.safetensors").write_bytes(b"not a safetensors file")
    cfg_path.write_text(json.dumps(cfg))
    with pytest.raises(ClaeError, match="not a readable safetensors file"):
        load_sae(tmp_path / "sae")


def test_spliced_action_error_small_for_good_sae():
    torch.manual_seed(0)
    policy = AttentionNavPolicy().eval()
    point = InterventionPoint("fused")
    obs = torch.randn(4000, 40)
    acts = point.read(policy, obs).detach()
    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=90, l1_coefficient=1e-4))
    train_sae(sae, acts, SAETrainConfig(steps=1500, lr=3e-3), progress=False)
    err = spliced_action_error(sae, policy, point, obs)
    untrained = StandardSAE(StandardSAEConfig(d_in=30, d_sae=90))
    assert err < 0.05 * spliced_action_error(untrained, policy, point, obs)


def test_encode_and_decode_by_hand_with_non_zero_biases():
    torch.manual_seed(3)
    sae = StandardSAE(StandardSAEConfig(d_in=3, d_sae=4))
    with torch.no_grad():
        sae.W_enc.copy_(torch.randn(3, 4))
        sae.W_dec.copy_(torch.randn(4, 3))
        sae.b_enc.copy_(torch.tensor([0.1, -0.2, 0.3, 0.0]))
        sae.b_dec.copy_(torch.tensor([0.5, -1.0, 2.0]))
    x = torch.tensor([[1.0, 2.0, -1.0]])
    latents = torch.tensor([[0.0, 2.0, 1.5, 0.0]])
    by_hand = torch.stack([sum(latents[0, j] * sae.W_dec[j, i] for j in range(4)) + sae.b_dec[i]
                           for i in range(3)])
    assert torch.allclose(sae.decode(latents)[0], by_hand)
    pre = torch.stack([sum((x[0, i] - sae.b_dec[i]) * sae.W_enc[i, j] for i in range(3))
                       + sae.b_enc[j] for j in range(4)])
    assert torch.allclose(sae.encode(x)[0], pre.clamp_min(0.0))
    assert bool((pre < 0).any()) and bool((pre > 0).any())  # the ReLU cuts some, keeps some
    plain = StandardSAE(StandardSAEConfig(d_in=3, d_sae=4, apply_b_dec_to_input=False))
    plain.load_state_dict(sae.state_dict())
    pre_plain = x[0] @ sae.W_enc + sae.b_enc
    assert torch.allclose(plain.encode(x)[0], pre_plain.clamp_min(0.0))


def test_a_config_from_a_dict_needs_only_the_fields_without_defaults():
    from clae_sdk.sae.base import SAEConfig

    cfg = StandardSAEConfig.from_dict({"architecture": "standard", "d_in": 3, "d_sae": 4})
    assert (cfg.d_in, cfg.d_sae, cfg.l1_coefficient, cfg.metadata) == (3, 4, 1e-3, {})
    with pytest.raises(ClaeError, match=r"^cfg\.json: missing field\(s\) d_sae$"):
        SAEConfig.from_dict({"d_in": 3})
    with pytest.raises(ClaeError, match=r"^cfg\.json: unknown field\(s\) bogus"):
        SAEConfig.from_dict({"d_in": 3, "d_sae": 4, "bogus": 1})


def test_the_report_holds_the_metrics_sae_eval_prints():
    from clae_sdk.sae.metrics import sae_report

    x, _, _ = planted_dictionary()
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=64))
    report = sae_report(sae, x[:256])
    assert list(report) == ["explained_variance", "l0", "dead_latents", "d_sae"]
    assert report["d_sae"] == 64
    assert report["explained_variance"] == explained_variance(sae, x[:256])
    assert report["l0"] == l0(sae, x[:256]) and report["dead_latents"] == dead_latents(sae, x[:256])


def test_a_fresh_sae_has_decoder_rows_of_norm_0_1_and_a_tied_encoder():
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=5, d_sae=7))
    assert torch.allclose(sae.W_dec.norm(dim=1), torch.full((7,), 0.1))
    assert torch.equal(sae.W_enc, sae.W_dec.T)


def test_the_training_loss_is_the_squared_error_plus_the_weighted_l1():
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=5, d_sae=7, l1_coefficient=0.5))
    x = torch.randn(4, 5)
    out = sae.training_loss(x)
    latents = sae.encode(x)
    mse = ((sae.decode(latents) - x) ** 2).sum(-1).mean()
    l1 = (latents * sae.W_dec.norm(dim=1)).sum(-1).mean()
    assert set(out) == {"loss", "mse", "l1", "latents"}
    assert torch.allclose(out["mse"], mse) and torch.allclose(out["l1"], l1)
    assert torch.allclose(out["loss"], mse + 0.5 * l1)  # l1_scale 1 by default
    assert torch.allclose(sae.training_loss(x, l1_scale=0.0)["loss"], mse)
