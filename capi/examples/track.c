/*
 * track.c: the arcgen C API from plain C, on the PUMA 560 at 1 kHz. Exits 0 only if every check
 * passes (capi/check.sh builds and runs it).
 *
 * 1. Exactness: run the controller along a desired trajectory with the state exactly on it
 *    (q = q_d, qd = qd_d). Then s = 0, and with the estimates held at the robot file's
 *    parameters (P = 0) the law's torque Y(q, qd, qd_r, qdd_r) a - K_d s is the rigid-body
 *    inverse dynamics: tau must equal arcgen_inverse_dynamics(q_d, qd_d, qdd_d) to 1e-9.
 * 2. Closed loop: 1 s of adaptive tracking, default gains, estimates starting 20 % low, on a
 *    plant integrated here from the library's own inverse dynamics (H(q) column by column,
 *    then qdd = H^-1 (tau - C qd - g), semi-implicit Euler at 10 kHz). The tracking error must
 *    shrink.
 * 3. Errors: NaN input (negative code, message naming the input and joint, the safe torque, the
 *    estimates untouched), an unknown robot, NULL arguments, an index past the last robot.
 *
 * Build (from the repository root, after cargo build --release -p arcgen-c):
 *   cc -std=c11 -Wall -Wextra -Werror -O2 capi/examples/track.c -Icapi/include \
 *      target/release/libarcgen_c.a -lm -o target/track && target/track
 */

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "arcgen.h"

#define ROBOT "puma560"
#define MAX_N 16
#define RATE 1000
#define SUBSTEPS 10

static int checks = 0;
static int failures = 0;

/* Counts a check; prints it (with the library's last message) when it fails. */
static void check(int ok, const char *what) {
    checks++;
    if (!ok) {
        failures++;
        fprintf(stderr, "FAIL: %s (arcgen_last_error: \"%s\")\n", what, arcgen_last_error());
    }
}

/* A smooth desired trajectory with exact derivatives: q_d,i = c_i + A sin(w_i t + phi_i). */
static void desired(size_t n, double t, double *q, double *qd, double *qdd) {
    for (size_t i = 0; i < n; i++) {
        double a = 0.3, w = 1.5 + 0.4 * (double)i, phi = 0.5 * (double)i, c = (i == 1) ? -0.5 : 0.1;
        q[i] = c + a * sin(w * t + phi);
        qd[i] = a * w * cos(w * t + phi);
        qdd[i] = -a * w * w * sin(w * t + phi);
    }
}

/* Largest |a - b| relative to max(1, max |b|). */
static double rel_err(size_t n, const double *a, const double *b) {
    double scale = 1.0, err = 0.0;
    for (size_t i = 0; i < n; i++) {
        scale = fmax(scale, fabs(b[i]));
        err = fmax(err, fabs(a[i] - b[i]));
    }
    return err / scale;
}

/* The plant's acceleration qdd = H(q)^-1 (tau - b(q, qd)), H and b from inverse dynamics. */
static int forward_dynamics(size_t n, const double *q, const double *qd, const double *tau, double *qdd) {
    double zero[MAX_N] = {0}, unit[MAX_N] = {0}, g[MAX_N], b[MAX_N], col[MAX_N], h[MAX_N][MAX_N];
    if (arcgen_inverse_dynamics(ROBOT, q, zero, zero, g) != ARCGEN_OK) return -1;
    if (arcgen_inverse_dynamics(ROBOT, q, qd, zero, b) != ARCGEN_OK) return -1;
    for (size_t j = 0; j < n; j++) {
        unit[j] = 1.0;
        if (arcgen_inverse_dynamics(ROBOT, q, zero, unit, col) != ARCGEN_OK) return -1;
        unit[j] = 0.0;
        for (size_t i = 0; i < n; i++) h[i][j] = col[i] - g[i];
    }
    /* Cholesky H = L L^T in place (lower triangle), then two triangular solves. */
    for (size_t j = 0; j < n; j++) {
        double d = h[j][j];
        for (size_t k = 0; k < j; k++) d -= h[j][k] * h[j][k];
        if (!(d > 0.0)) return -1;
        h[j][j] = sqrt(d);
        for (size_t i = j + 1; i < n; i++) {
            double s = h[i][j];
            for (size_t k = 0; k < j; k++) s -= h[i][k] * h[j][k];
            h[i][j] = s / h[j][j];
        }
    }
    for (size_t i = 0; i < n; i++) {
        double s = tau[i] - b[i];
        for (size_t k = 0; k < i; k++) s -= h[i][k] * qdd[k];
        qdd[i] = s / h[i][i];
    }
    for (size_t i = n; i-- > 0;) {
        double s = qdd[i];
        for (size_t k = i + 1; k < n; k++) s -= h[k][i] * qdd[k];
        qdd[i] = s / h[i][i];
    }
    return 0;
}

/* Part 1: on the trajectory, with P = 0, the torque is the inverse dynamics. */
static double exactness(size_t n, double dt) {
    double lambda[MAX_N], kd[MAX_N], p[10 * MAX_N], p0[10 * MAX_N] = {0}, a[10 * MAX_N], a0[10 * MAX_N];
    double q[MAX_N], qd[MAX_N], qdd[MAX_N], tau[MAX_N], tau_id[MAX_N], worst = 0.0;
    arcgen_controller *c = arcgen_controller_new(ROBOT);
    check(c != NULL, "arcgen_controller_new(\"" ROBOT "\")");
    if (c == NULL) return INFINITY;
    check(arcgen_controller_gains(c, lambda, kd, p) == ARCGEN_OK, "read the default gains");
    check(arcgen_controller_set_gains(c, lambda, kd, p0) == ARCGEN_OK, "set P = 0");
    check(arcgen_robot_params(ROBOT, a0) == ARCGEN_OK, "read the robot file's parameters");
    for (int k = 0; k < RATE; k++) {
        desired(n, k * dt, q, qd, qdd);
        int ok = arcgen_controller_step(c, q, qd, q, qd, qdd, dt, tau) == ARCGEN_OK;
        ok = ok && arcgen_inverse_dynamics(ROBOT, q, qd, qdd, tau_id) == ARCGEN_OK;
        if (!ok) {
            check(0, "a cycle on the trajectory");
            break;
        }
        worst = fmax(worst, rel_err(n, tau, tau_id));
    }
    check(worst <= 1e-9, "tau = inverse dynamics on the trajectory (to 1e-9)");
    check(arcgen_controller_estimates(c, a) == ARCGEN_OK, "read the estimates");
    check(memcmp(a, a0, 10 * n * sizeof(double)) == 0, "P = 0 holds the estimates at the robot file's");
    arcgen_controller_free(c);
    return worst;
}

/* Part 2: adaptive tracking of the plant from an offset start with wrong estimates; the RMS
 * tracking errors (rad) over the first and the last 100 ms. */
static void closed_loop(size_t n, double dt, double *rms_first, double *rms_last) {
    double q[MAX_N], qd[MAX_N], qdd[MAX_N], q_d[MAX_N], qd_d[MAX_N], qdd_d[MAX_N], tau[MAX_N], a[10 * MAX_N];
    double first = 0.0, last = 0.0, h = dt / SUBSTEPS;
    arcgen_controller *c = arcgen_controller_new_for_period(ROBOT, dt);
    check(c != NULL, "arcgen_controller_new_for_period(\"" ROBOT "\", dt)");
    *rms_first = *rms_last = INFINITY;
    if (c == NULL) return;
    check(arcgen_robot_params(ROBOT, a) == ARCGEN_OK, "read the robot file's parameters");
    for (size_t j = 0; j < 10 * n; j++) a[j] *= 0.8;
    check(arcgen_controller_set_estimates(c, a) == ARCGEN_OK, "start the estimates 20 % low");
    desired(n, 0.0, q, qd, qdd);
    for (size_t i = 0; i < n; i++) q[i] += (i % 2 ? -0.05 : 0.05);
    for (int k = 0; k < RATE; k++) {
        desired(n, k * dt, q_d, qd_d, qdd_d);
        if (arcgen_controller_step(c, q, qd, q_d, qd_d, qdd_d, dt, tau) != ARCGEN_OK) {
            check(0, "a closed-loop cycle");
            break;
        }
        double e2 = 0.0;
        for (size_t i = 0; i < n; i++) e2 += (q[i] - q_d[i]) * (q[i] - q_d[i]);
        if (k < RATE / 10) first += e2;
        if (k >= RATE - RATE / 10) last += e2;
        for (int sub = 0; sub < SUBSTEPS; sub++) {
            if (forward_dynamics(n, q, qd, tau, qdd) != 0) {
                check(0, "the plant's forward dynamics");
                k = RATE;
                break;
            }
            for (size_t i = 0; i < n; i++) {
                qd[i] += h * qdd[i];
                q[i] += h * qd[i];
            }
        }
    }
    *rms_first = sqrt(first / (RATE / 10) / (double)n);
    *rms_last = sqrt(last / (RATE / 10) / (double)n);
    check(*rms_last < 0.2 * *rms_first, "the tracking error shrinks to a fifth");
    check(*rms_last < 5e-3, "the tracking error ends below 5 mrad RMS");
    arcgen_controller_free(c);
}

/* Part 3: errors are codes and messages, never crashes. */
static void error_paths(size_t n, double dt) {
    double q[MAX_N], qd[MAX_N], qdd[MAX_N], tau[MAX_N], a0[10 * MAX_N], a1[10 * MAX_N];
    arcgen_controller *c = arcgen_controller_new(ROBOT);
    check(c != NULL, "arcgen_controller_new");
    if (c == NULL) return;
    desired(n, 0.0, q, qd, qdd);
    check(arcgen_controller_step(c, q, qd, q, qd, qdd, dt, tau) == ARCGEN_OK, "a good cycle");
    check(arcgen_controller_estimates(c, a0) == ARCGEN_OK, "read the estimates");
    qd[2] = NAN;
    int rc = arcgen_controller_step(c, q, qd, q, qd, qdd, dt, tau);
    check(rc == ARCGEN_ERROR_INVALID_INPUT, "NaN in qd: ARCGEN_ERROR_INVALID_INPUT");
    check(strstr(arcgen_last_error(), "qd[2]") != NULL, "the message names qd[2]");
    printf("  NaN in qd[2]: code %d, \"%s\"\n", rc, arcgen_last_error());
    int finite = 1;
    for (size_t i = 0; i < n; i++) finite = finite && isfinite(tau[i]);
    check(finite, "tau holds the (finite) safe torque");
    check(arcgen_controller_estimates(c, a1) == ARCGEN_OK && memcmp(a0, a1, 10 * n * sizeof(double)) == 0,
          "the estimates are untouched by the rejected cycle");
    check(arcgen_controller_step(c, q, qd, q, qd, qdd, -dt, tau) == ARCGEN_ERROR_INVALID_INPUT, "dt < 0 refused");
    check(arcgen_controller_step(NULL, q, qd, q, qd, qdd, dt, tau) == ARCGEN_ERROR_NULL, "NULL controller");
    check(arcgen_controller_step(c, NULL, qd, q, qd, qdd, dt, tau) == ARCGEN_ERROR_NULL, "NULL q");
    check(arcgen_controller_new("no_such_robot") == NULL, "unknown robot: NULL");
    check(strstr(arcgen_last_error(), "no_such_robot") != NULL, "the message names the robot");
    check(arcgen_inverse_dynamics("no_such_robot", q, q, q, tau) == ARCGEN_ERROR_UNKNOWN_ROBOT, "unknown robot");
    check(arcgen_robot_name(arcgen_robot_count()) == NULL, "no robot past the end");
    arcgen_controller_free(c);
    arcgen_controller_free(NULL);
}

int main(void) {
    size_t n = 0;
    double dt = 1.0 / RATE, rms_first, rms_last;
    printf("track: arcgen %s, %zu built-in robots:", arcgen_version(), arcgen_robot_count());
    for (size_t i = 0; i < arcgen_robot_count(); i++) printf(" %s", arcgen_robot_name(i));
    printf("\n");
    check(arcgen_robot_dof(ROBOT, &n) == ARCGEN_OK, "arcgen_robot_dof");
    if (n == 0 || n > MAX_N) {
        fprintf(stderr, "FAIL: %s has %zu joints (this example handles 1 to %d)\n", ROBOT, n, MAX_N);
        return 1;
    }
    double worst = exactness(n, dt);
    printf("  %s (%zu joints), %d cycles at %d Hz on the trajectory with P = 0: "
           "max |tau - inverse dynamics| / max(1, |tau|) = %.3g\n",
           ROBOT, n, RATE, RATE, worst);
    closed_loop(n, dt, &rms_first, &rms_last);
    printf("  closed loop, 1 s, estimates 20 %% low, 50 mrad offset: RMS error %.2f mrad (first 100 ms) -> "
           "%.3f mrad (last 100 ms)\n",
           1e3 * rms_first, 1e3 * rms_last);
    error_paths(n, dt);
    printf("track: %d checks, %d failed: %s\n", checks, failures, failures ? "FAIL" : "PASS");
    return failures ? 1 : 0;
}
