/* The paper's regulation flown through the C interface (include/sms20.h), as a flight framework
 * would: a static slot of SMS20_CONTROLLER_SIZE bytes, the paper's configuration, arming on the
 * initial state (one step at t = 0, the cold start), then one step per recorded state.
 *
 *     cc -std=c11 -I flight-image/include flight-image/c/paper_regulation.c \
 *        target/release/libflight_image.a -lm -lpthread -ldl -o paper_regulation
 *     ./paper_regulation flight-image/fixtures/paper_regulation_head.csv
 *
 * The CSV is a trajectory.csv of `sms-sim run scenarios/paper_regulation.toml` (columns t, q_*,
 * qd_*, u_*): the states are flown and every command is compared with the u the Rust
 * simulator recorded at that state and time. Exit status 0 when every command matches to
 * 1e-12 relative (per step: the largest |u_c - u_rust| over the largest |u_rust|), the health
 * reports no error and the mode is the finite-time one. */
#include "sms20.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static _Alignas(SMS20_CONTROLLER_ALIGN) unsigned char slot[SMS20_CONTROLLER_SIZE];

enum { MAX_LINE = 1 << 16 };
static char line[MAX_LINE];

/* Column indices of t, q_*, qd_*, u_* in the header; 0 on success. */
static int columns(char *header, int q[SMS20_DOF], int qd[SMS20_DOF], int u[SMS20_DOF]) {
  int nq = 0, nqd = 0, nu = 0, col = 0;
  for (char *tok = strtok(header, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), col++) {
    if (strncmp(tok, "q_", 2) == 0 && nq < SMS20_DOF) q[nq++] = col;
    else if (strncmp(tok, "qd_", 3) == 0 && nqd < SMS20_DOF) qd[nqd++] = col;
    else if (strncmp(tok, "u_", 2) == 0 && nu < SMS20_DOF) u[nu++] = col;
  }
  return (nq == SMS20_DOF && nqd == SMS20_DOF && nu == SMS20_DOF) ? 0 : -1;
}

/* One row: t, x = [q; qd] and the recorded command. */
static int row(char *text, const int q[SMS20_DOF], const int qd[SMS20_DOF],
               const int u[SMS20_DOF], double *t, double x[SMS20_STATES],
               double u_rec[SMS20_DOF]) {
  double v[256];
  int n = 0;
  for (char *tok = strtok(text, ",\r\n"); tok && n < 256; tok = strtok(NULL, ",\r\n")) {
    v[n++] = strtod(tok, NULL);
  }
  if (n < 1 + 3 * SMS20_DOF) return -1;
  *t = v[0];
  for (int j = 0; j < SMS20_DOF; j++) {
    x[j] = v[q[j]];
    x[SMS20_DOF + j] = v[qd[j]];
    u_rec[j] = v[u[j]];
  }
  return 0;
}

static double rel_diff(const double *a, const double *b) {
  double diff = 0.0, scale = 0.0;
  for (int j = 0; j < SMS20_DOF; j++) {
    diff = fmax(diff, fabs(a[j] - b[j]));
    scale = fmax(scale, fabs(b[j]));
  }
  return diff == 0.0 ? 0.0 : diff / scale;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s trajectory.csv\n", argv[0]);
    return 2;
  }
  FILE *f = fopen(argv[1], "r");
  if (!f) {
    perror(argv[1]);
    return 2;
  }
  int q[SMS20_DOF], qd[SMS20_DOF], u_col[SMS20_DOF];
  if (!fgets(line, MAX_LINE, f) || columns(line, q, qd, u_col) != 0) {
    fprintf(stderr, "%s: expected columns t, q_*, qd_*, u_*\n", argv[1]);
    return 2;
  }

  Sms20Config config;
  Sms20ConfigError error;
  Sms20Controller *ctrl = (Sms20Controller *)slot;
  if (sms20_config_paper(&config, SMS20_LAW_FINITE_TIME_SDRE) != SMS20_OK ||
      sms20_init(ctrl, &config, &error) != SMS20_OK) {
    fprintf(stderr, "sms20_init: error %d at index %d (value %g)\n", error.code, error.index,
            error.value);
    return 1;
  }

  double t, x[SMS20_STATES], u[SMS20_DOF], u_rec[SMS20_DOF], worst = 0.0;
  Sms20Health health;
  int steps = 0, armed = 0;
  while (fgets(line, MAX_LINE, f)) {
    if (row(line, q, qd, u_col, &t, x, u_rec) != 0) {
      fprintf(stderr, "%s: row %d is short\n", argv[1], steps + 2);
      return 2;
    }
    if (!armed) { /* Arming: the cold start on the initial state. */
      if (sms20_step(ctrl, 0.0, x, u, &health) != SMS20_OK) return 1;
      armed = 1;
    }
    int status = sms20_step(ctrl, t, x, u, &health);
    if (status != SMS20_OK || health.error != SMS20_STEP_OK ||
        health.mode != SMS20_MODE_FINITE_TIME) {
      fprintf(stderr, "step %d: status %d, error %u, mode %u\n", steps, status, health.error,
              health.mode);
      return 1;
    }
    worst = fmax(worst, rel_diff(u, u_rec));
    steps++;
  }
  fclose(f);
  printf("C interface: %d steps of the paper's regulation, max relative difference of u from "
         "the Rust run %.3e\n", steps, worst);
  return (steps > 0 && worst <= 1e-12) ? 0 : 1;
}
