"""Tiny run files for the run-file tests: seconds of work end to end."""

from pathlib import Path

# 40 steps x 2 envs x 8 drones of activations, a 16-latent SAE trained for 20 steps,
# 2 PPO updates of 8 steps x 16 agents, evaluations of one 1 s episode
TINY = """\
[run]
name = "tiny"

[collect]
steps = 40
envs = 2
episode_seconds = 1.0

[sae]
d_sae = 16
steps = 20
batch_size = 128
l1_warm_up_steps = 5

[probe]
k = 3

[steer]
num_envs = 2
num_steps = 8
episode_seconds = 0.5
total_steps = 256
num_minibatches = 4
update_epochs = 2

[eval]
methods = {methods}
episodes = 1
batch = 1
episode_seconds = 1.0
alpha = 0.5
eta = 0.1
"""
METHODS = '["base", "clae", "fixed-scalar", "linear-probe"]'


def write_run(path: Path, extra: str = "", methods: str = METHODS, text: str | None = None
              ) -> Path:
    """A tiny run file at ``path``, with ``extra`` TOML appended (later keys: new tables)."""
    path.write_text((TINY.format(methods=methods) if text is None else text) + extra)
    return path


def set_field(text: str, section: str, key: str, value: str) -> str:
    """``text`` with ``[section] key = value`` (``value`` as TOML): the key's line replaced,
    or added under the section's header, or a new section appended."""
    lines, header, inside = text.splitlines(), f"[{section}]", False
    for i, line in enumerate(lines):
        if line.startswith("["):
            inside = line == header
        elif inside and line.split("=")[0].strip() == key:
            lines[i] = f"{key} = {value}"
            return "\n".join(lines) + "\n"
    if header in lines:
        lines.insert(lines.index(header) + 1, f"{key} = {value}")
        return "\n".join(lines) + "\n"
    return text + f"\n{header}\n{key} = {value}\n"
