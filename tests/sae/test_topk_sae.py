import torch
from helpers import planted_dictionary

from clae_sdk.plugins import get
from clae_sdk.sae import SAETrainConfig, load_sae, save_sae, train_sae
from clae_sdk.sae.metrics import explained_variance, l0


def test_topk_basis_registered_by_plugin_trains_and_roundtrips(tmp_path):
    cls = get("sae_bases", "topk")
    x, directions, _ = planted_dictionary()
    torch.manual_seed(0)
    sae = cls(cls.config_class(d_in=30, d_sae=64, k=3))
    train_sae(sae, x, SAETrainConfig(steps=2000, batch_size=512, lr=3e-3, l1_warm_up_steps=0),
              progress=False)
    assert l0(sae, x) <= 3.0
    assert explained_variance(sae, x) >= 0.9
    save_sae(sae, tmp_path)
    loaded = load_sae(tmp_path)
    assert type(loaded) is cls and loaded.cfg.k == 3
    assert torch.equal(loaded(x[:50]), sae(x[:50]))
