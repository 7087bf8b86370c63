/* The controller as a Simulink Level-2 C MEX S-function, over sms20_glue.c.
 *
 * UNTESTED: MATLAB's headers (simstruc.h, simulink.c) are not on the machines this project is
 * built and tested on, so this file has never been compiled. The glue it calls is the one the
 * Octave MEX function uses, tested in CI (.ci/steps/ and matlab/replay_regulation.m).
 *
 * Build (MATLAB, from matlab/, after `cargo build --release -p flight-image --lib`):
 *   mex -I../flight-image/include sfun_sms20.c sms20_glue.c ../target/release/libflight_image.a -lpthread -ldl -lm
 *
 * Block:   input 1  x = [q; qd] (40)
 *          output 1 u (20): base force (N, inertial), torques on the base's XYZ Euler angles
 *                   and the joint torques (N m)
 *          output 2 health (16, sms20_mex('health_names') gives the names)
 * Sample time: discrete, 1 ms (the flight law's 1 kHz), offset 0; t is the block's time.
 * Parameters: none (the paper's regulation), or six: Q (40), R (20), F (40), Tf, q_ref (20),
 *   max_gain_age_s; the law is the finite-time SDRE.
 * mdlStart allocates and configures the controller into PWork[0] (a configuration error stops
 * the simulation through ssSetErrorStatus, naming the field and value); the first mdlOutputs
 * makes the cold start on the initial state (the input is not valid in mdlStart), then every
 * mdlOutputs is one control step; mdlTerminate frees it. A bad state gives the safe command
 * (zero force) and the health says why; it does not stop the simulation. */
#define S_FUNCTION_NAME sfun_sms20
#define S_FUNCTION_LEVEL 2

#include "simstruc.h"
#include "sms20_glue.h"

#include <stdlib.h>
#include <string.h>

#define SAMPLE_TIME 1e-3
#define N_PARAMS 6

/* ssSetErrorStatus keeps the pointer: the message must outlive the call. */
static char error_message[SMS20_GLUE_MESSAGE];

static void fail(SimStruct *S, const char *message) {
  strncpy(error_message, message, sizeof error_message - 1);
  error_message[sizeof error_message - 1] = '\0';
  ssSetErrorStatus(S, error_message);
}

static void mdlInitializeSizes(SimStruct *S) {
  ssSetNumSFcnParams(S, N_PARAMS);
  if (ssGetNumSFcnParams(S) != ssGetSFcnParamsCount(S)) {
    ssSetNumSFcnParams(S, 0);
    if (ssGetSFcnParamsCount(S) != 0) {
      fail(S, "sfun_sms20: give no parameters (the paper's problem) or six: Q, R, F, Tf, q_ref, max_gain_age_s");
      return;
    }
  }
  ssSetNumContStates(S, 0);
  ssSetNumDiscStates(S, 0);
  if (!ssSetNumInputPorts(S, 1)) return;
  ssSetInputPortWidth(S, 0, SMS20_STATES);
  ssSetInputPortDirectFeedThrough(S, 0, 1);
  ssSetInputPortRequiredContiguous(S, 0, 1);
  if (!ssSetNumOutputPorts(S, 2)) return;
  ssSetOutputPortWidth(S, 0, SMS20_DOF);
  ssSetOutputPortWidth(S, 1, SMS20_GLUE_HEALTH_FIELDS);
  ssSetNumSampleTimes(S, 1);
  ssSetNumPWork(S, 1);
  ssSetOptions(S, SS_OPTION_EXCEPTION_FREE_CODE);
}

static void mdlInitializeSampleTimes(SimStruct *S) {
  ssSetSampleTime(S, 0, SAMPLE_TIME);
  ssSetOffsetTime(S, 0, 0.0);
}

/* Parameter `k` into dst (n doubles), or an error naming it. */
static int param(SimStruct *S, int k, const char *name, double *dst, size_t n) {
  const mxArray *p = ssGetSFcnParam(S, k);
  if (!mxIsDouble(p) || mxGetNumberOfElements(p) != n) {
    char m[SMS20_GLUE_MESSAGE];
    snprintf(m, sizeof m, "sfun_sms20: parameter %s must be %d doubles", name, (int)n);
    fail(S, m);
    return 0;
  }
  memcpy(dst, mxGetPr(p), n * sizeof *dst);
  return 1;
}

#define MDL_START
static void mdlStart(SimStruct *S) {
  Sms20Config cfg;
  sms20_glue_config_paper(&cfg, SMS20_LAW_FINITE_TIME_SDRE);
  if (ssGetSFcnParamsCount(S) == N_PARAMS) {
    if (!param(S, 0, "Q", cfg.q, SMS20_STATES) || !param(S, 1, "R", cfg.r, SMS20_DOF) ||
        !param(S, 2, "F", cfg.f, SMS20_STATES) || !param(S, 3, "Tf", &cfg.tf, 1) ||
        !param(S, 4, "q_ref", cfg.q_ref, SMS20_DOF) ||
        !param(S, 5, "max_gain_age_s", &cfg.max_gain_age_s, 1)) {
      return;
    }
  }
  Sms20Glue *g = calloc(1, sizeof *g);
  char msg[SMS20_GLUE_MESSAGE];
  if (!g) {
    fail(S, "sfun_sms20: out of memory");
    return;
  }
  if (sms20_glue_open(g, &cfg, msg) != SMS20_OK) {
    free(g);
    char m[SMS20_GLUE_MESSAGE];
    snprintf(m, sizeof m, "sfun_sms20: %s", msg);
    fail(S, m);
    return;
  }
  ssGetPWork(S)[0] = g;
}

static void mdlOutputs(SimStruct *S, int_T tid) {
  (void)tid;
  Sms20Glue *g = ssGetPWork(S)[0];
  const real_T *x = ssGetInputPortRealSignal(S, 0);
  real_T *u = ssGetOutputPortRealSignal(S, 0);
  real_T *health = ssGetOutputPortRealSignal(S, 1);
  char msg[SMS20_GLUE_MESSAGE];
  if (!g) return;
  if (!g->started && sms20_glue_start(g, x, msg) != SMS20_OK) {
    /* A cold start on a bad initial state: the steps that follow give the safe command and
     * their health says why; nothing to stop here. */
  }
  g->started = 1;
  sms20_glue_step(g, ssGetT(S), x, u, health, msg);
}

static void mdlTerminate(SimStruct *S) {
  Sms20Glue *g = ssGetPWork(S)[0];
  if (g) {
    sms20_glue_close(g);
    free(g);
    ssGetPWork(S)[0] = NULL;
  }
}

#ifdef MATLAB_MEX_FILE
#include "simulink.c"
#else
#include "cg_sfun.h"
#endif
