/* CLAE onboard core: everything an application includes. */
#ifndef CLAE_H
#define CLAE_H

#include "clae_base.h"
#include "clae_behavior.h"
#include "clae_cameras.h"
#include "clae_config.h"
#include "clae_edit.h"
#include "clae_math.h"
#include "clae_model.h"
#include "clae_obs.h"
#include "clae_robot.h"
#include "clae_sae.h"
#include "clae_sdf.h"
#include "clae_steer.h"

/* The model compiled in from the generated header (clae_model_data.c). */
const clae_model_t *clae_model(void);

#endif
