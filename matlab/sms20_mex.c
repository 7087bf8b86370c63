/* The controller as an Octave / MATLAB MEX function, over sms20_glue.c.
 *
 *   h = sms20_mex('init')                 % the paper's regulation (finite-time SDRE)
 *   h = sms20_mex('init', cfg)            % cfg: struct, any of q (40), r (20), f (40), tf,
 *                                         % q_ref (20), max_gain_age_s, law (0, 1, 2); a
 *                                         % missing field is the paper's
 *   sms20_mex('start', h, x0)             % the cold start on the initial state (40)
 *   [u, health] = sms20_mex('step', h, t, x)   % u (20 x 1), health: struct of named fields
 *   sms20_mex('reset', h);  sms20_mex('close', h);
 *   names = sms20_mex('health_names')     % the health fields, in the Simulink port's order
 *
 * Build (Octave):  mkoctfile --mex -I../flight-image/include sms20_mex.c sms20_glue.c \
 *                    ../target/release/libflight_image.a -lpthread -ldl -lm
 * Build (MATLAB):  mex -I../flight-image/include sms20_mex.c sms20_glue.c \
 *                    ../target/release/libflight_image.a -lpthread -ldl -lm
 * Errors are MATLAB errors with an identifier (sms20:config, sms20:shape, sms20:handle,
 * sms20:usage) and the message naming the field and value. A bad state is not an error: it
 * gives the safe command (zero force), and health.error says why. */
#include "mex.h"
#include "sms20_glue.h"

#include <string.h>

#define MAX_CONTROLLERS 8

static Sms20Glue table[MAX_CONTROLLERS];
static int in_use[MAX_CONTROLLERS];

static void close_all(void) {
  for (int i = 0; i < MAX_CONTROLLERS; i++) {
    if (in_use[i]) sms20_glue_close(&table[i]);
    in_use[i] = 0;
  }
}

static Sms20Glue *handle(const mxArray *a) {
  if (!mxIsDouble(a) || mxGetNumberOfElements(a) != 1) {
    mexErrMsgIdAndTxt("sms20:handle", "handle: expected the scalar that sms20_mex('init') returned");
  }
  double v = mxGetScalar(a);
  int i = (int)v - 1;
  if (v != (double)(i + 1) || i < 0 || i >= MAX_CONTROLLERS || !in_use[i]) {
    mexErrMsgIdAndTxt("sms20:handle", "handle %g: no open controller", v);
  }
  return &table[i];
}

/* The doubles of `a`, which must have exactly `n` elements. */
static const double *doubles(const mxArray *a, size_t n, const char *name) {
  if (!mxIsDouble(a) || mxIsComplex(a) || mxIsSparse(a)) {
    mexErrMsgIdAndTxt("sms20:shape", "%s: expected a real double array", name);
  }
  if (mxGetNumberOfElements(a) != n) {
    mexErrMsgIdAndTxt("sms20:shape", "%s: expected %d elements, got %d", name, (int)n,
                      (int)mxGetNumberOfElements(a));
  }
  return mxGetPr(a);
}

/* cfg.name copied into dst (n doubles) when the field exists. */
static void field(const mxArray *cfg, const char *name, double *dst, size_t n) {
  const mxArray *f = mxGetField(cfg, 0, name);
  if (f) memcpy(dst, doubles(f, n, name), n * sizeof *dst);
}

static void init(int nlhs, mxArray *plhs[], int nrhs, const mxArray *prhs[]) {
  int i = 0;
  while (i < MAX_CONTROLLERS && in_use[i]) i++;
  if (i == MAX_CONTROLLERS) mexErrMsgIdAndTxt("sms20:handle", "all %d controllers are open", MAX_CONTROLLERS);
  Sms20Config cfg;
  double law = SMS20_LAW_FINITE_TIME_SDRE;
  if (nrhs > 1) {
    if (!mxIsStruct(prhs[1])) mexErrMsgIdAndTxt("sms20:usage", "init: cfg must be a struct");
    field(prhs[1], "law", &law, 1);
  }
  if (law != 0.0 && law != 1.0 && law != 2.0) {
    mexErrMsgIdAndTxt("sms20:config", "law = %g: must be 0 (finite-time SDRE), 1 (infinite-horizon SDRE) or 2 (LQR)", law);
  }
  sms20_glue_config_paper(&cfg, (uint32_t)law);
  if (nrhs > 1) {
    field(prhs[1], "q", cfg.q, SMS20_STATES);
    field(prhs[1], "r", cfg.r, SMS20_DOF);
    field(prhs[1], "f", cfg.f, SMS20_STATES);
    field(prhs[1], "tf", &cfg.tf, 1);
    field(prhs[1], "q_ref", cfg.q_ref, SMS20_DOF);
    field(prhs[1], "max_gain_age_s", &cfg.max_gain_age_s, 1);
  }
  char msg[SMS20_GLUE_MESSAGE];
  if (sms20_glue_open(&table[i], &cfg, msg) != SMS20_OK) mexErrMsgIdAndTxt("sms20:config", "%s", msg);
  in_use[i] = 1;
  (void)nlhs; /* the handle is returned even when not assigned (ans) */
  plhs[0] = mxCreateDoubleScalar(i + 1);
}

static mxArray *health_struct(const double *h) {
  const char *names[SMS20_GLUE_HEALTH_FIELDS];
  for (int i = 0; i < SMS20_GLUE_HEALTH_FIELDS; i++) names[i] = sms20_glue_health_name(i);
  mxArray *s = mxCreateStructMatrix(1, 1, SMS20_GLUE_HEALTH_FIELDS, names);
  for (int i = 0; i < SMS20_GLUE_HEALTH_FIELDS; i++) mxSetFieldByNumber(s, 0, i, mxCreateDoubleScalar(h[i]));
  return s;
}

void mexFunction(int nlhs, mxArray *plhs[], int nrhs, const mxArray *prhs[]) {
  static int registered = 0;
  if (!registered) {
    mexAtExit(close_all);
    registered = 1;
  }
  if (nrhs < 1 || !mxIsChar(prhs[0])) {
    mexErrMsgIdAndTxt("sms20:usage", "usage: sms20_mex('init' | 'start' | 'step' | 'reset' | 'close' | 'health_names', ...)");
  }
  char cmd[16];
  mxGetString(prhs[0], cmd, sizeof cmd);
  char msg[SMS20_GLUE_MESSAGE];
  if (strcmp(cmd, "init") == 0) {
    init(nlhs, plhs, nrhs, prhs);
  } else if (strcmp(cmd, "start") == 0) {
    if (nrhs != 3) mexErrMsgIdAndTxt("sms20:usage", "usage: sms20_mex('start', h, x0)");
    Sms20Glue *g = handle(prhs[1]);
    if (sms20_glue_start(g, doubles(prhs[2], SMS20_STATES, "x0"), msg) != SMS20_OK) {
      mexErrMsgIdAndTxt("sms20:step", "start: %s", msg);
    }
  } else if (strcmp(cmd, "step") == 0) {
    if (nrhs != 4) mexErrMsgIdAndTxt("sms20:usage", "usage: [u, health] = sms20_mex('step', h, t, x)");
    Sms20Glue *g = handle(prhs[1]);
    double t = *doubles(prhs[2], 1, "t");
    const double *x = doubles(prhs[3], SMS20_STATES, "x");
    plhs[0] = mxCreateDoubleMatrix(SMS20_DOF, 1, mxREAL);
    double h[SMS20_GLUE_HEALTH_FIELDS];
    sms20_glue_step(g, t, x, mxGetPr(plhs[0]), h, msg);
    if (nlhs > 1) plhs[1] = health_struct(h);
  } else if (strcmp(cmd, "reset") == 0) {
    if (nrhs != 2) mexErrMsgIdAndTxt("sms20:usage", "usage: sms20_mex('reset', h)");
    sms20_glue_reset(handle(prhs[1]));
  } else if (strcmp(cmd, "close") == 0) {
    if (nrhs != 2) mexErrMsgIdAndTxt("sms20:usage", "usage: sms20_mex('close', h)");
    Sms20Glue *g = handle(prhs[1]);
    sms20_glue_close(g);
    in_use[g - table] = 0;
  } else if (strcmp(cmd, "health_names") == 0) {
    const char *names[SMS20_GLUE_HEALTH_FIELDS];
    for (int i = 0; i < SMS20_GLUE_HEALTH_FIELDS; i++) names[i] = sms20_glue_health_name(i);
    plhs[0] = mxCreateCharMatrixFromStrings(SMS20_GLUE_HEALTH_FIELDS, names);
  } else {
    mexErrMsgIdAndTxt("sms20:usage", "unknown command '%s'", cmd);
  }
}
