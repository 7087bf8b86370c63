/* The paper's regulation flown through the two-task entry points of the C interface
 * (include/sms20.h), as a flight framework would schedule them, here in one thread: a static
 * slot of SMS20_TWO_TASK_SIZE bytes, the paper's configuration, arming on the initial state
 * (the LQR fallback), then on every recorded state (control tick k) the gain task
 * `sms20_gain_solve` when k is a multiple of the gain period P, and the command task
 * `sms20_command` on every tick.
 *
 *     cc -std=c11 -I flight-image/include flight-image/c/two_task_regulation.c \
 *        target/release/libflight_image.a -lm -lpthread -ldl -o two_task_regulation
 *     ./two_task_regulation flight-image/fixtures/paper_regulation_head.csv 5 > commands.csv
 *
 * Prints one line per tick: k, gain state, gain age (ticks), mode, u (%.17g, exact), for the
 * caller to compare with the Rust two-task law (tests/c_program.rs does). Exit status 0 when
 * every gain solve published, every command came from a fresh gain of age k mod P ticks in the
 * finite-time mode. */
#include "sms20.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static _Alignas(SMS20_TWO_TASK_ALIGN) unsigned char slot[SMS20_TWO_TASK_SIZE];

enum { MAX_LINE = 1 << 16 };
static char line[MAX_LINE];

/* Column indices of q_* and qd_* in the header; 0 on success. */
static int columns(char *header, int q[SMS20_DOF], int qd[SMS20_DOF]) {
  int nq = 0, nqd = 0, col = 0;
  for (char *tok = strtok(header, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), col++) {
    if (strncmp(tok, "q_", 2) == 0 && nq < SMS20_DOF) q[nq++] = col;
    else if (strncmp(tok, "qd_", 3) == 0 && nqd < SMS20_DOF) qd[nqd++] = col;
  }
  return (nq == SMS20_DOF && nqd == SMS20_DOF) ? 0 : -1;
}

/* One row: t and x = [q; qd]. */
static int row(char *text, const int q[SMS20_DOF], const int qd[SMS20_DOF], double *t,
               double x[SMS20_STATES]) {
  double v[256];
  int n = 0;
  for (char *tok = strtok(text, ",\r\n"); tok && n < 256; tok = strtok(NULL, ",\r\n")) {
    v[n++] = strtod(tok, NULL);
  }
  if (n < 1 + 2 * SMS20_DOF) return -1;
  *t = v[0];
  for (int j = 0; j < SMS20_DOF; j++) {
    x[j] = v[q[j]];
    x[SMS20_DOF + j] = v[qd[j]];
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc != 3 || atoi(argv[2]) < 1) {
    fprintf(stderr, "usage: %s trajectory.csv GAIN_PERIOD_TICKS\n", argv[0]);
    return 2;
  }
  const unsigned long long period = (unsigned long long)atoi(argv[2]);
  FILE *f = fopen(argv[1], "r");
  if (!f) {
    perror(argv[1]);
    return 2;
  }
  int q[SMS20_DOF], qd[SMS20_DOF];
  if (!fgets(line, MAX_LINE, f) || columns(line, q, qd) != 0) {
    fprintf(stderr, "%s: expected columns t, q_*, qd_*\n", argv[1]);
    return 2;
  }

  Sms20Config config;
  Sms20ConfigError error;
  Sms20TwoTask *ctrl = (Sms20TwoTask *)slot;
  if (sms20_config_paper(&config, SMS20_LAW_FINITE_TIME_SDRE) != SMS20_OK ||
      sms20_two_task_init(ctrl, &config, &error) != SMS20_OK) {
    fprintf(stderr, "sms20_two_task_init: error %d at index %d (value %g)\n", error.code,
            error.index, error.value);
    return 1;
  }

  double t, x[SMS20_STATES], u[SMS20_DOF];
  Sms20Health health;
  Sms20GainHealth gain;
  unsigned long long k = 0;
  int armed = 0;
  while (fgets(line, MAX_LINE, f)) {
    if (row(line, q, qd, &t, x) != 0) {
      fprintf(stderr, "%s: row %llu is short\n", argv[1], k + 2);
      return 2;
    }
    if (!armed) { /* Arming on the initial state: the LQR fallback and the first gain. */
      if (sms20_two_task_arm(ctrl, 0, 0.0, x, &gain) != SMS20_OK) {
        fprintf(stderr, "arming: error %u\n", gain.error);
        return 1;
      }
      armed = 1;
    }
    if (k % period == 0) { /* The gain task's turn (low priority). */
      int status = sms20_gain_solve(ctrl, k, t, x, &gain);
      if (status != SMS20_OK || gain.serial != k / period + 1) {
        fprintf(stderr, "tick %llu: gain solve status %d, error %u, serial %llu\n", k, status,
                gain.error, (unsigned long long)gain.serial);
        return 1;
      }
    }
    int status = sms20_command(ctrl, k, t, x, u, &health); /* The command task's, every tick. */
    if (status != SMS20_OK || health.gain_state != SMS20_GAIN_FRESH ||
        health.gain_age_ticks != k % period || health.mode != SMS20_MODE_FINITE_TIME) {
      fprintf(stderr, "tick %llu: status %d, error %u, gain state %u, age %llu, mode %u\n", k,
              status, health.error, health.gain_state,
              (unsigned long long)health.gain_age_ticks, health.mode);
      return 1;
    }
    printf("%llu,%u,%llu,%u", k, health.gain_state, (unsigned long long)health.gain_age_ticks,
           health.mode);
    for (int j = 0; j < SMS20_DOF; j++) printf(",%.17g", u[j]);
    printf("\n");
    k++;
  }
  fclose(f);
  return k > 0 ? 0 : 1;
}
