"""What the onboard C core accepts: its fixed sizes and capacity limits.

The same numbers are ``#define``d in ``firmware/core/clae_config.h``; a test checks that
the two agree. The kinds are the ids the generated header writes for the C enums.
"""

from __future__ import annotations

OBS_DIM, ACTION_DIM = 40, 4
LIMITS: dict[str, int] = {
    "CLAE_MAX_HIDDEN": 16,
    "CLAE_MAX_FEED_FORWARD": 256,
    "CLAE_MAX_D_SAE": 512,
    "CLAE_MAX_LATENTS": 32,
    "CLAE_MAX_PARAMS": 64,
    "CLAE_MAX_HEAD_DIM": 32,
    "CLAE_MAX_STEER_HIDDEN": 128,
    "CLAE_MAX_PEERS": 10,
    "CLAE_MAX_OBSTACLES": 32,
    "CLAE_MAX_CAMERAS": 8,
}
EDIT_FORMS = {"affine": "CLAE_EDIT_AFFINE", "multiplicative": "CLAE_EDIT_MULTIPLICATIVE"}
SPLICES = {"reconstruction": "CLAE_SPLICE_RECONSTRUCTION",
           "error_preserving": "CLAE_SPLICE_ERROR_PRESERVING"}
HEADS = {"beta": "CLAE_HEAD_BETA", "gaussian": "CLAE_HEAD_GAUSSIAN",
         "gaussian_tanh": "CLAE_HEAD_GAUSSIAN_TANH"}
# behaviors with a head in firmware/core/clae_behavior.c (the SDK behavior's name, as
# steer_config.json's field 'behavior' records it -> the C id and the head size)
BEHAVIORS = {"velocity": ("CLAE_BEHAVIOR_VELOCITY", 9),
             "formation": ("CLAE_BEHAVIOR_FORMATION", 25),
             "stealth": ("CLAE_BEHAVIOR_CAMERA", 18)}
SAE_ARCHITECTURES = ("standard",)
