/* See sms20_glue.h. */
#include "sms20_glue.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const HEALTH_NAMES[SMS20_GLUE_HEALTH_FIELDS] = {
    "mode",                 /* SMS20_MODE_* */
    "error",                /* SMS20_STEP_* */
    "error_index",          /* state entry, -1 */
    "care_path",            /* SMS20_CARE_* */
    "care_fallback",        /* 0 or 1 */
    "care_residual_plus",
    "care_residual_minus",
    "care_iterations_plus",
    "care_iterations_minus",
    "lyapunov_residual",
    "controllability_margin",
    "observability_margin",
    "time_to_go",           /* s */
    "gain_state",           /* SMS20_GAIN_* */
    "gain_age_ticks",       /* Inf before the first gain */
    "gain_age_s",
};

const char *sms20_glue_health_name(int i) {
  return (i >= 0 && i < SMS20_GLUE_HEALTH_FIELDS) ? HEALTH_NAMES[i] : NULL;
}

void sms20_glue_health_vector(const Sms20Health *h, double *out) {
  const double v[SMS20_GLUE_HEALTH_FIELDS] = {
      h->mode,
      h->error,
      h->error_index,
      h->care_path,
      h->care_fallback,
      h->care_residual_plus,
      h->care_residual_minus,
      h->care_iterations_plus,
      h->care_iterations_minus,
      h->lyapunov_residual,
      h->controllability_margin,
      h->observability_margin,
      h->time_to_go,
      h->gain_state,
      h->gain_age_ticks == UINT64_MAX ? INFINITY : (double)h->gain_age_ticks,
      h->gain_age_s,
  };
  memcpy(out, v, sizeof v);
}

void sms20_glue_config_message(const Sms20ConfigError *e, char *message) {
  const char *field = "?", *need = "";
  switch (e->code) {
    case SMS20_ERR_CONFIG_Q: field = "q"; need = "finite and >= 0"; break;
    case SMS20_ERR_CONFIG_R: field = "r"; need = "finite and > 0"; break;
    case SMS20_ERR_CONFIG_F: field = "f"; need = "finite and >= 0"; break;
    case SMS20_ERR_CONFIG_TF: field = "tf"; need = "finite and > 0"; break;
    case SMS20_ERR_CONFIG_Q_REF: field = "q_ref"; need = "finite"; break;
    case SMS20_ERR_CONFIG_MAX_GAIN_AGE: field = "max_gain_age_s"; need = "finite and > 0"; break;
    case SMS20_ERR_CONFIG_LAW:
      snprintf(message, SMS20_GLUE_MESSAGE, "law: must be 0 (finite-time SDRE), 1 (infinite-horizon SDRE) or 2 (LQR)");
      return;
    case SMS20_ERR_NULL: snprintf(message, SMS20_GLUE_MESSAGE, "a pointer argument was null"); return;
    case SMS20_ERR_ALIGN: snprintf(message, SMS20_GLUE_MESSAGE, "the controller slot is misaligned"); return;
    default:
      snprintf(message, SMS20_GLUE_MESSAGE, "controller set-up failed (code %d: a build defect)", e->code);
      return;
  }
  if (e->index >= 0) {
    snprintf(message, SMS20_GLUE_MESSAGE, "%s[%d] = %.17g: must be %s", field, e->index, e->value, need);
  } else {
    snprintf(message, SMS20_GLUE_MESSAGE, "%s = %.17g: must be %s", field, e->value, need);
  }
}

void sms20_glue_step_message(const Sms20Health *h, char *message) {
  switch (h->error) {
    case SMS20_STEP_OK: snprintf(message, SMS20_GLUE_MESSAGE, "ok"); break;
    case SMS20_STEP_NON_FINITE_STATE:
      snprintf(message, SMS20_GLUE_MESSAGE, "x[%d] is NaN or infinite", h->error_index);
      break;
    case SMS20_STEP_NON_FINITE_TIME: snprintf(message, SMS20_GLUE_MESSAGE, "t is NaN or infinite"); break;
    case SMS20_STEP_DYNAMICS: snprintf(message, SMS20_GLUE_MESSAGE, "the dynamics failed (mass matrix, overflow)"); break;
    case SMS20_STEP_SOLVER: snprintf(message, SMS20_GLUE_MESSAGE, "a Riccati / Lyapunov / exponential solve failed"); break;
    case SMS20_STEP_NON_FINITE_COMMAND: snprintf(message, SMS20_GLUE_MESSAGE, "the computed command is not finite"); break;
    case SMS20_STEP_NO_GAIN: snprintf(message, SMS20_GLUE_MESSAGE, "no gain was ever solved"); break;
    default: snprintf(message, SMS20_GLUE_MESSAGE, "step error %u", h->error); break;
  }
}

int sms20_glue_config_paper(Sms20Config *config, uint32_t law) {
  return sms20_config_paper(config, law);
}

int sms20_glue_open(Sms20Glue *g, const Sms20Config *config, char *message) {
  g->raw = NULL;
  g->ctrl = NULL;
  g->started = 0;
  /* malloc's alignment (16 on the hosts MATLAB runs on) may be below the slot's on some
   * platform: over-allocate and align by hand. */
  unsigned char *raw = malloc(SMS20_CONTROLLER_SIZE + SMS20_CONTROLLER_ALIGN);
  if (!raw) {
    snprintf(message, SMS20_GLUE_MESSAGE, "out of memory for the controller (%d bytes)", SMS20_CONTROLLER_SIZE);
    return SMS20_ERR_NULL;
  }
  uintptr_t p = ((uintptr_t)raw + SMS20_CONTROLLER_ALIGN - 1) & ~(uintptr_t)(SMS20_CONTROLLER_ALIGN - 1);
  Sms20ConfigError error;
  int status = sms20_init((Sms20Controller *)p, config, &error);
  if (status != SMS20_OK) {
    sms20_glue_config_message(&error, message);
    free(raw);
    return status;
  }
  g->raw = raw;
  g->ctrl = (Sms20Controller *)p;
  return SMS20_OK;
}

int sms20_glue_step(Sms20Glue *g, double t, const double *x, double *u, double *health,
                    char *message) {
  if (!g->ctrl) {
    snprintf(message, SMS20_GLUE_MESSAGE, "the controller is closed");
    return SMS20_ERR_NULL;
  }
  Sms20Health h;
  int status = sms20_step(g->ctrl, t, x, u, &h);
  if (health) sms20_glue_health_vector(&h, health);
  if (status != SMS20_OK) sms20_glue_step_message(&h, message);
  return status;
}

int sms20_glue_start(Sms20Glue *g, const double *x0, char *message) {
  double u[SMS20_DOF];
  int status = sms20_glue_step(g, 0.0, x0, u, NULL, message);
  if (status == SMS20_OK) g->started = 1;
  return status;
}

int sms20_glue_reset(Sms20Glue *g) {
  g->started = 0;
  return g->ctrl ? sms20_reset(g->ctrl) : SMS20_ERR_NULL;
}

void sms20_glue_close(Sms20Glue *g) {
  if (!g) return;
  free(g->raw);
  g->raw = NULL;
  g->ctrl = NULL;
  g->started = 0;
}
