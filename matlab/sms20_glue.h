/* The one C glue of the MATLAB/Octave MEX function (sms20_mex.c) and the Simulink S-function
 * (sfun_sms20.c) over the controller's C interface (flight-image/include/sms20.h): a heap slot
 * of the right size and alignment, the configuration from arrays, the cold start on the
 * initial state, one step, the health as a vector of named doubles, and every error as a
 * message that names the field, the entry and the value. No MATLAB header here: the glue is
 * compiled and tested with the plain C compiler and Octave's mkoctfile alike. */
#ifndef SMS20_GLUE_H
#define SMS20_GLUE_H

#include "sms20.h"

#include <stddef.h>

/* Entries of the health vector (sms20_glue_health_vector), in this order; names from
 * sms20_glue_health_name. */
#define SMS20_GLUE_HEALTH_FIELDS 16

/* Bytes of a message buffer that holds every glue message. */
#define SMS20_GLUE_MESSAGE 256

/* One controller: its slot (SMS20_CONTROLLER_SIZE bytes aligned to SMS20_CONTROLLER_ALIGN,
 * inside `raw`) and whether the cold start on the initial state was done. */
typedef struct Sms20Glue {
  void *raw;
  Sms20Controller *ctrl;
  int started;
} Sms20Glue;

/* The paper's regulation problem (Table 3 weights, F = 20 Q, Tf = 10 s, the section 5.2
 * target) for `law` (SMS20_LAW_*). Returns SMS20_OK or the C interface's code. */
int sms20_glue_config_paper(Sms20Config *config, uint32_t law);

/* Allocate and initialise a controller with `config`. Returns SMS20_OK, or an SMS20_ERR_*
 * code with `message` (SMS20_GLUE_MESSAGE bytes) naming the field, entry and value. */
int sms20_glue_open(Sms20Glue *g, const Sms20Config *config, char *message);

/* The cold start on the initial state `x0` (SMS20_STATES doubles): one step at t = 0 whose
 * command is discarded, as `sms-sim run` and the flight process do before their clock starts,
 * so that every control period (the first included) runs warm. */
int sms20_glue_start(Sms20Glue *g, const double *x0, char *message);

/* One control step at time `t` and state `x`: the command into `u` (SMS20_DOF doubles), the
 * health into `health` (SMS20_GLUE_HEALTH_FIELDS doubles, may be NULL). Returns SMS20_OK, or
 * SMS20_ERR_STEP (the safe command: zero force) with `message` saying why. */
int sms20_glue_step(Sms20Glue *g, double t, const double *x, double *u, double *health,
                    char *message);

/* Forget the warm start (a new manoeuvre); the next step is cold unless started again. */
int sms20_glue_reset(Sms20Glue *g);

/* Free the slot (a NULL or closed glue is a no-op). */
void sms20_glue_close(Sms20Glue *g);

/* Name of health entry `i` (NULL past the last). */
const char *sms20_glue_health_name(int i);

/* The health record as SMS20_GLUE_HEALTH_FIELDS doubles, in sms20_glue_health_name order. */
void sms20_glue_health_vector(const Sms20Health *h, double *out);

/* A configuration error as text: "r[3] = -1: must be finite and > 0". */
void sms20_glue_config_message(const Sms20ConfigError *e, char *message);

/* Why a step produced the safe command, as text: "x[23] is NaN or infinite". */
void sms20_glue_step_message(const Sms20Health *h, char *message);

#endif /* SMS20_GLUE_H */
