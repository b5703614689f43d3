/*
 * paper_law.c - the paper's ASC method (Ozkan & Ozgoren, section 7) as a C controller of
 * asc_testbed/include/asc_controller.h. Self-contained: C99 and <math.h>, no testbed code.
 *
 * Per tick (t, theta_R, dtheta_R measured; the plan from the spec's plan table):
 *   1. PD command on the right arm's joints (section 8):
 *        alpha = ddthR* + kd (dthR* - dthR) + kp wrap(thR* - thR)
 *   2. the chain's consistent state from theta_R by kinematics (eqs. 1-9: right arm forward,
 *      the object, then the left arm's inverse kinematics with its elbow sign sigma_L);
 *   3. H0 = K1R alpha1 + K2R alpha2 + K3R alpha3 + K0 (eq. 49, the K's of Ek F as corrected
 *      in docs/paper.md), z = sin theta3R;
 *      outside the neighbourhood: F0 = H0 / (a2 a3 z) (eq. 57), no deviation;
 *      inside it: F0 = H0 z / (a2 a3 (z^2 + z0^2)), z0 = H0 / (2 a2 a3 F0*) (eq. 58), and
 *      the weighted minimum-norm deviation of eq. 56 (its denominator corrected),
 *        alpha_hat_i = v_i K_i E0 / sum_j v_j K_j^2,  v_i = prod_{k != i} w_k,
 *        E0 = a2 a3 F0 z - H0 (eq. 51),
 *      so that theta_R'' = alpha + alpha_hat meets eq. 49 with the bounded F0 (eq. 50);
 *   4. the torques of L1, L2, R1 by the paper's route: lambda_R from eqs. 47-48 with
 *      F2R = M2R / a2 (eq. 37), lambda_L = -(lambda_R + F) (eqs. 41-42), the torques from
 *      the joint rows M1L, M2L, M1R (eqs. 34-36); finite at sin theta3R = 0.
 *
 * The neighbourhood: [control.params] window = [t0, t1] (s) if given; otherwise the
 * threshold window of the testbed's built-in "paper" method, the ticks where |F0| of eq. 57
 * on the planned motion (alpha = ddthR*) exceeds F0*, computed once in asc_create from the
 * plan table.
 *
 * [control.params] (all optional; defaults = the testbed's [control] defaults):
 *   kp (1/s^2, 100), kd (1/s, 20), F0_max (F0*, N, 50), weights = [w1, w2, w3] (the
 *   diagonal of W_R, eq. 52; 1, 1, 1), window = [t0, t1] (s; default: the threshold).
 * Diagnostics: active (1 in the neighbourhood), F0 (the F0 acting, N), F0_raw (eq. 57, N),
 * z (sin theta3R).
 *
 * Build: asc-testbed build-controller examples/paper-law-c/paper_law.c
 */
#include "asc_controller.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define N_DIAG 4
static const char* const DIAG_NAMES[N_DIAG] = {"active", "F0", "F0_raw", "z"};

#define SINGULAR_SIN_THETA2 1e-6 /* |sin theta2| below this: the arm stretched or folded */

typedef struct {
    double a0, a1, a2, b1, b2, b3, a3, m1, m2, m3, g, I3;
} sys_t;

typedef struct {
    sys_t s;
    double kp, kd, F0max, winv[3];
    int sigma_L;
    int nj, n_obs;
    int jR[3];                      /* observation indices of R1, R2, R3 */
    const double* plan;             /* the spec's plan table (valid until destroy) */
    int rows, cols;
    int cq[3], cdq[3], cddq[3];     /* plan columns of q, dq, ddq of R1..R3 */
    int explicit_window;
    double w0, w1;                  /* window = [w0, w1] */
    unsigned char* active;          /* threshold window: 1 at the ticks inside */
    char err[256];
} law_t;

static double wrap(double a) { return atan2(sin(a), cos(a)); }

/* ---- kinematics (eqs. 1-9) -------------------------------------------------------------- */

/* One arm's inverse position, velocity and acceleration for its wrist (x, y) relative to
 * its base, link-3 angle phi and their rates; out: th1..3, dth1..3, ddth1..3. 0 or -1. */
static int arm_ik(const sys_t* s, double x, double y, double phi, double vx, double vy,
                  double vphi, double ax, double ay, double aphi, int sigma, double* out) {
    double a1 = s->a1, a2 = s->a2;
    double c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2.0 * a1 * a2);
    double s2sq = 1.0 - c2 * c2;
    if (!(s2sq >= 0.0)) return -1;                /* out of reach */
    double s2 = sqrt(s2sq);
    if (s2 < SINGULAR_SIN_THETA2) return -2;      /* stretched or folded */
    s2 *= sigma;
    double th2 = atan2(s2, c2);                   /* eq. 4 (erratum: atan2(s, c)) */
    double A = (a1 + a2 * c2) * x + a2 * s2 * y;
    double B = (a1 + a2 * c2) * y - a2 * s2 * x;
    double th1 = atan2(B, A);
    double th3 = wrap(phi - th1 - th2);
    double s1 = sin(th1), c1 = cos(th1), s12 = sin(th1 + th2), c12 = cos(th1 + th2);
    double det = a1 * a2 * s2;
    double j11 = -a1 * s1 - a2 * s12, j12 = -a2 * s12, j21 = a1 * c1 + a2 * c12, j22 = a2 * c12;
    double d1 = (j22 * vx - j12 * vy) / det;
    double d2 = (-j21 * vx + j11 * vy) / det;
    double d12 = d1 + d2;
    double bx = ax + a1 * c1 * d1 * d1 + a2 * c12 * d12 * d12;
    double by = ay + a1 * s1 * d1 * d1 + a2 * s12 * d12 * d12;
    double dd1 = (j22 * bx - j12 * by) / det;
    double dd2 = (-j21 * bx + j11 * by) / det;
    out[0] = th1; out[1] = th2; out[2] = th3;
    out[3] = d1; out[4] = d2; out[5] = vphi - d1 - d2;
    out[6] = dd1; out[7] = dd2; out[8] = aphi - dd1 - dd2;
    return 0;
}

/* The chain's state q = [th1L th2L th3L th1R th2R th3R xp yp thb] with rates and
 * accelerations from the right arm's joints (P = base_R + a1 e(th1) + a2 e(th12) +
 * b3 e(th123), thb = th123 - pi, then the left arm's inverse kinematics). 0 or the
 * arm_ik code of the left arm. */
static int chain_from_right(const sys_t* s, const double* th, const double* dth,
                            const double* ddth, int sigma_L, double* q, double* dq,
                            double* ddq) {
    double a1 = s->a1, a2 = s->a2, b3 = s->b3;
    double t1 = th[0], t2 = th[1], t3 = th[2], d1 = dth[0], d2 = dth[1], d3 = dth[2];
    double e1 = ddth[0], e2 = ddth[1], e3 = ddth[2];
    double t12 = t1 + t2, t123 = t1 + t2 + t3;
    double d12 = d1 + d2, d123 = d1 + d2 + d3;
    double e12 = e1 + e2, e123 = e1 + e2 + e3;
    double c1 = cos(t1), s1 = sin(t1), c12 = cos(t12), s12 = sin(t12);
    double c123 = cos(t123), s123 = sin(t123);
    double xp = s->a0 + a1 * c1 + a2 * c12 + b3 * c123;
    double yp = a1 * s1 + a2 * s12 + b3 * s123;
    double vx = -a1 * s1 * d1 - a2 * s12 * d12 - b3 * s123 * d123;
    double vy = a1 * c1 * d1 + a2 * c12 * d12 + b3 * c123 * d123;
    double ax = -a1 * (s1 * e1 + c1 * d1 * d1) - a2 * (s12 * e12 + c12 * d12 * d12)
                - b3 * (s123 * e123 + c123 * d123 * d123);
    double ay = a1 * (c1 * e1 - s1 * d1 * d1) + a2 * (c12 * e12 - s12 * d12 * d12)
                + b3 * (c123 * e123 - s123 * d123 * d123);
    double tb = wrap(t123 - M_PI);
    double c = cos(tb), sn = sin(tb);
    double L[9];
    int st = arm_ik(s, xp - b3 * c, yp - b3 * sn, tb, vx + b3 * d123 * sn, vy - b3 * d123 * c,
                    d123, ax + b3 * (e123 * sn + d123 * d123 * c),
                    ay - b3 * (e123 * c - d123 * d123 * sn), e123, sigma_L, L);
    if (st != 0) return st;
    q[0] = L[0]; q[1] = L[1]; q[2] = L[2]; q[3] = t1; q[4] = t2; q[5] = t3;
    q[6] = xp; q[7] = yp; q[8] = tb;
    dq[0] = L[3]; dq[1] = L[4]; dq[2] = L[5]; dq[3] = d1; dq[4] = d2; dq[5] = d3;
    dq[6] = vx; dq[7] = vy; dq[8] = d123;
    ddq[0] = L[6]; ddq[1] = L[7]; ddq[2] = L[8]; ddq[3] = e1; ddq[4] = e2; ddq[5] = e3;
    ddq[6] = ax; ddq[7] = ay; ddq[8] = e123;
    return 0;
}

/* ---- eq. 49: K1R, K2R, K3R, K0 and z = sin th3R (Ek F, corrected) ----------------------- */
static void h0_terms(const sys_t* s, double t1, double t2, double t3, double thb, double d1,
                     double d2, double* K, double* K0, double* z) {
    double a1 = s->a1, a2 = s->a2, a3 = s->a3, b3 = s->b3, m3 = s->m3, I3 = s->I3;
    double d12 = d1 + d2;
    double I12 = s->m2 * s->b2 * (a1 * cos(t2) + s->b2);
    double I2 = s->m2 * s->b2 * s->b2;
    double B2 = s->m2 * a1 * s->b2 * sin(t2) * d1 * d1 + s->m2 * s->g * s->b2 * cos(t1 + t2);
    double c3 = cos(t3), s3 = sin(t3), c23 = cos(t2 + t3), s23 = sin(t2 + t3);
    K[0] = a3 * c3 * I12 + a2 * m3 * b3 * (a1 * c23 + a2 * c3 + b3) - a2 * I3;
    K[1] = a3 * c3 * I2 + a2 * m3 * b3 * (a2 * c3 + b3) - a2 * I3;
    K[2] = a2 * (m3 * b3 * b3 - I3);
    *K0 = a3 * c3 * B2 + a2 * m3 * b3 * (a1 * d1 * d1 * s23 + a2 * d12 * d12 * s3 - s->g * cos(thb));
    *z = s3;
}

/* eq. 57: F0 = H0 / (a2 a3 z); +-inf at z = 0 unless H0 = 0 too. */
static double f0_raw(const sys_t* s, double H0, double z) {
    double den = s->a2 * s->a3 * z;
    if (den != 0.0) return H0 / den;
    if (H0 == 0.0) return 0.0;
    return H0 > 0.0 ? INFINITY : -INFINITY;
}

/* eq. 58: F0 = H0 z / (a2 a3 (z^2 + z0^2)), z0 = H0 / (2 a2 a3 F0*); |F0| <= F0*. */
static double f0_bounded(const sys_t* s, double H0, double z, double F0max) {
    double z0 = H0 / (2.0 * s->a2 * s->a3 * F0max);
    double den = s->a2 * s->a3 * (z * z + z0 * z0);
    return den > 0.0 ? H0 * z / den : 0.0;
}

/* ---- eqs. 28-32: the rows of M q'' + h of joints 1 and 2 of one arm (Ek B, D corrected) -- */
static void arm_rows(const sys_t* s, double th1, double th2, double d1, double d2, double e1,
                     double e2, double* r1, double* r2) {
    double a1 = s->a1, b1 = s->b1, b2 = s->b2, m1 = s->m1, m2 = s->m2;
    double c2 = cos(th2), s2 = sin(th2);
    double I1 = m1 * b1 * b1 + m2 * (a1 * a1 + 2 * a1 * b2 * c2 + b2 * b2);
    double I12 = m2 * b2 * (a1 * c2 + b2);
    double I2 = m2 * b2 * b2;
    double G1 = s->g * (m1 * b1 + m2 * a1);
    double G12c = m2 * s->g * b2 * cos(th1 + th2);
    double mab = m2 * a1 * b2 * s2;
    *r1 = I1 * e1 + I12 * e2 - mab * d2 * (2 * d1 + d2) + G1 * cos(th1) + G12c;
    *r2 = I12 * e1 + I2 * e2 + mab * d1 * d1 + G12c;
}

/* ---- eqs. 34-48: T1L, T2L, T1R of L12-R1 for a given F0 --------------------------------- */
static void paper_route(const sys_t* s, const double* q, const double* dq, const double* ddq,
                        double F0, double* tau) {
    double a1 = s->a1, a2 = s->a2;
    double M1L, M2L, M1R, M2R;
    arm_rows(s, q[0], q[1], dq[0], dq[1], ddq[0], ddq[1], &M1L, &M2L);
    arm_rows(s, q[3], q[4], dq[3], dq[4], ddq[3], ddq[4], &M1R, &M2R);
    double c12 = cos(q[3] + q[4]), s12 = sin(q[3] + q[4]);
    double F2R = M2R / a2;                              /* eq. 37 with 47-48 */
    double l1R = -F2R * s12 + F0 * c12;                 /* eq. 47 */
    double l2R = F2R * c12 + F0 * s12;                  /* eq. 48 */
    double l1L = -(l1R + s->m3 * ddq[6]);               /* eq. 41, F1 = m3 xp'' */
    double l2L = -(l2R + s->m3 * ddq[7] + s->m3 * s->g); /* eq. 42, F2 = m3 (yp'' + g) */
    double sL1 = sin(q[0]), cL1 = cos(q[0]), sL12 = sin(q[0] + q[1]), cL12 = cos(q[0] + q[1]);
    double s1R = sin(q[3]), c1R = cos(q[3]);
    /* eqs. 34-36: T = M - (Phi_1 lambda_1 + Phi_2 lambda_2) */
    tau[0] = M1L - (-(a1 * sL1 + a2 * sL12) * l1L + (a1 * cL1 + a2 * cL12) * l2L);
    tau[1] = M2L - (-a2 * sL12 * l1L + a2 * cL12 * l2L);
    tau[2] = M1R - (-(a1 * s1R + a2 * s12) * l1R + (a1 * c1R + a2 * c12) * l2R);
}

/* ---- the ABI ---------------------------------------------------------------------------- */

int asc_abi_version(void) { return ASC_ABI_VERSION; }

static void* fail(char* err, int err_len, law_t* L, const char* msg) {
    if (err != NULL && err_len > 0) snprintf(err, (size_t)err_len, "%s", msg);
    if (L != NULL) {
        free(L->active);
        free(L);
    }
    return NULL;
}

static const char* const KNOWN_PARAMS[] = {"kp", "kd", "F0_max", "weights[0]", "weights[1]",
                                           "weights[2]", "window[0]", "window[1]"};

void* asc_create(const asc_spec* spec, char* err, int err_len) {
    char msg[256];
    if (spec->abi_version != ASC_ABI_VERSION)
        return fail(err, err_len, NULL, "the spec's ABI version is not this header's");
    if (spec->n_actuated != 3 || strcmp(spec->actuated_names[0], "L1") != 0 ||
        strcmp(spec->actuated_names[1], "L2") != 0 || strcmp(spec->actuated_names[2], "R1") != 0)
        return fail(err, err_len, NULL,
                    "the paper's law drives L1, L2, R1 in this order (control.actuated)");
    for (int i = 0; i < spec->n_params; ++i) {
        int known = 0;
        for (size_t k = 0; k < sizeof KNOWN_PARAMS / sizeof KNOWN_PARAMS[0]; ++k)
            known |= strcmp(spec->param_names[i], KNOWN_PARAMS[k]) == 0;
        if (!known) {
            snprintf(msg, sizeof msg, "unknown [control.params] key %s (known: kp, kd, F0_max, "
                     "weights, window)", spec->param_names[i]);
            return fail(err, err_len, NULL, msg);
        }
    }
    if (spec->n_string_params > 0) {
        snprintf(msg, sizeof msg, "[control.params] %s: the paper's law takes numbers only",
                 spec->string_param_names[0]);
        return fail(err, err_len, NULL, msg);
    }
    law_t* L = (law_t*)calloc(1, sizeof(law_t));
    if (L == NULL) return fail(err, err_len, NULL, "out of memory");
    static const char* const SYS[12] = {"a0", "a1", "a2", "b1", "b2", "b3",
                                        "a3", "m1", "m2", "m3", "g",  "I3"};
    double* dst[12] = {&L->s.a0, &L->s.a1, &L->s.a2, &L->s.b1, &L->s.b2, &L->s.b3,
                       &L->s.a3, &L->s.m1, &L->s.m2, &L->s.m3, &L->s.g,  &L->s.I3};
    for (int i = 0; i < 12; ++i) {
        *dst[i] = asc_spec_system(spec, SYS[i], NAN);
        if (!isfinite(*dst[i])) {
            snprintf(msg, sizeof msg, "the spec has no system value %s", SYS[i]);
            return fail(err, err_len, L, msg);
        }
    }
    L->kp = asc_spec_param(spec, "kp", 100.0);
    L->kd = asc_spec_param(spec, "kd", 20.0);
    L->F0max = asc_spec_param(spec, "F0_max", 50.0);
    if (!(L->F0max > 0.0)) return fail(err, err_len, L, "F0_max must be > 0 N");
    for (int i = 0; i < 3; ++i) {
        char key[16];
        snprintf(key, sizeof key, "weights[%d]", i);
        double w = asc_spec_param(spec, key, 1.0);
        if (!(w > 0.0)) return fail(err, err_len, L, "weights must be > 0");
        L->winv[i] = 1.0 / w;
    }
    int has0 = asc_spec_index(spec->n_params, spec->param_names, "window[0]") >= 0;
    int has1 = asc_spec_index(spec->n_params, spec->param_names, "window[1]") >= 0;
    if (has0 != has1) return fail(err, err_len, L, "window must be [t0, t1] in s");
    L->explicit_window = has0;
    L->w0 = asc_spec_param(spec, "window[0]", 0.0);
    L->w1 = asc_spec_param(spec, "window[1]", 0.0);
    L->nj = spec->n_joints;
    L->n_obs = spec->n_obs;
    static const char* const RJ[3] = {"R1", "R2", "R3"};
    for (int i = 0; i < 3; ++i) {
        char key[16];
        L->jR[i] = asc_spec_joint(spec, RJ[i]);
        if (L->jR[i] < 0) return fail(err, err_len, L, "the spec measures no joint R1, R2, R3");
        snprintf(key, sizeof key, "q_%s", RJ[i]);
        L->cq[i] = asc_spec_plan_column(spec, key);
        snprintf(key, sizeof key, "dq_%s", RJ[i]);
        L->cdq[i] = asc_spec_plan_column(spec, key);
        snprintf(key, sizeof key, "ddq_%s", RJ[i]);
        L->cddq[i] = asc_spec_plan_column(spec, key);
        if (L->cq[i] < 0 || L->cdq[i] < 0 || L->cddq[i] < 0)
            return fail(err, err_len, L, "the plan table lacks the columns of R1, R2, R3");
    }
    int cthb = asc_spec_plan_column(spec, "q_theta_b");
    if (cthb < 0) return fail(err, err_len, L, "the plan table lacks q_theta_b");
    L->plan = spec->plan;
    L->rows = spec->plan_rows;
    L->cols = spec->plan_cols;
    if (L->rows < 1) return fail(err, err_len, L, "the plan table is empty");
    double sl = asc_spec_trajectory(spec, "elbows[0]", NAN);
    if (!(sl == 1.0 || sl == -1.0)) return fail(err, err_len, L, "trajectory elbows[0] must be +-1");
    L->sigma_L = (int)sl;
    if (!L->explicit_window) { /* the threshold window: |F0| of eq. 57 on the plan > F0* */
        L->active = (unsigned char*)calloc((size_t)L->rows, 1);
        if (L->active == NULL) return fail(err, err_len, L, "out of memory");
        for (int i = 0; i < L->rows; ++i) {
            const double* r = L->plan + (size_t)i * (size_t)L->cols;
            double K[3], K0, z;
            h0_terms(&L->s, r[L->cq[0]], r[L->cq[1]], r[L->cq[2]], r[cthb], r[L->cdq[0]],
                     r[L->cdq[1]], K, &K0, &z);
            double H0 = K[0] * r[L->cddq[0]] + K[1] * r[L->cddq[1]] + K[2] * r[L->cddq[2]] + K0;
            L->active[i] = fabs(f0_raw(&L->s, H0, z)) > L->F0max;
        }
    }
    return L;
}

int asc_reset(void* inst, uint64_t seed) {
    (void)seed; /* stateless between ticks */
    ((law_t*)inst)->err[0] = '\0';
    return ASC_OK;
}

int asc_n_diagnostics(void* inst) {
    (void)inst;
    return N_DIAG;
}

const char* asc_diagnostic_name(void* inst, int i) {
    (void)inst;
    return (i >= 0 && i < N_DIAG) ? DIAG_NAMES[i] : NULL;
}

const char* asc_last_error(void* inst) { return ((law_t*)inst)->err; }

static const char* ik_error(int code) {
    return code == -1 ? "arm L is out of reach" : "arm L is singular (sin theta2L = 0)";
}

int asc_step(void* inst, const double* obs, int n_obs, double* tau, int n_tau, double* diag,
             int n_diag) {
    law_t* L = (law_t*)inst;
    const sys_t* s = &L->s;
    if (n_obs != L->n_obs || n_tau != 3 || n_diag != N_DIAG) {
        snprintf(L->err, sizeof L->err, "sizes n_obs = %d, n_tau = %d, n_diag = %d; expected "
                 "%d, 3, %d", n_obs, n_tau, n_diag, L->n_obs, N_DIAG);
        return ASC_ERR_SIZE;
    }
    long tick = (long)obs[ASC_OBS_TICK];
    double t = obs[ASC_OBS_T];
    if (tick < 0 || tick >= L->rows) {
        snprintf(L->err, sizeof L->err, "tick %ld is outside the plan table (%d rows)", tick,
                 L->rows);
        return ASC_ERR_INPUT;
    }
    double th[3], dth[3], alpha[3];
    const double* r = L->plan + (size_t)tick * (size_t)L->cols;
    for (int i = 0; i < 3; ++i) {
        th[i] = obs[ASC_OBS_Q + L->jR[i]];
        dth[i] = obs[ASC_OBS_DQ(L->nj) + L->jR[i]];
        if (!isfinite(th[i]) || !isfinite(dth[i])) {
            snprintf(L->err, sizeof L->err, "the state thetaR, dthetaR is not finite");
            return ASC_ERR_INPUT;
        }
        /* 1. the PD command (section 8) */
        alpha[i] = r[L->cddq[i]] + L->kd * (r[L->cdq[i]] - dth[i]) + L->kp * wrap(r[L->cq[i]] - th[i]);
    }
    /* 2. the consistent chain */
    double q[9], dq[9], ddq[9];
    int st = chain_from_right(s, th, dth, alpha, L->sigma_L, q, dq, ddq);
    if (st != 0) {
        snprintf(L->err, sizeof L->err, "%s", ik_error(st));
        return ASC_ERR_NUMERIC;
    }
    /* 3. eq. 49, 57; in the neighbourhood 58, 51, 56 */
    double K[3], K0, z;
    h0_terms(s, q[3], q[4], q[5], q[8], dq[3], dq[4], K, &K0, &z);
    double H0 = K[0] * alpha[0] + K[1] * alpha[1] + K[2] * alpha[2] + K0;
    double F0r = f0_raw(s, H0, z), F0 = F0r;
    int active = L->explicit_window ? (L->w0 <= t && t <= L->w1) : L->active[tick];
    if (active) {
        F0 = f0_bounded(s, H0, z, L->F0max);
        double E0 = s->a2 * s->a3 * F0 * z - H0;
        double wk[3], den = 0.0, a2[3];
        for (int i = 0; i < 3; ++i) {
            wk[i] = L->winv[i] * K[i];
            den += wk[i] * K[i];
        }
        if (!(den > 0.0)) {
            snprintf(L->err, sizeof L->err, "eq. 56 is degenerate: K1R = K2R = K3R = 0");
            return ASC_ERR_NUMERIC;
        }
        double f = E0 / den;
        for (int i = 0; i < 3; ++i) a2[i] = alpha[i] + wk[i] * f;
        st = chain_from_right(s, th, dth, a2, L->sigma_L, q, dq, ddq);
        if (st != 0) {
            snprintf(L->err, sizeof L->err, "%s", ik_error(st));
            return ASC_ERR_NUMERIC;
        }
    }
    if (!isfinite(F0)) {
        snprintf(L->err, sizeof L->err, "ASC of L1-L2-R1: sin theta3R = %.3g, F0 of eq. 57 is "
                 "%g and no neighbourhood covers t", z, F0);
        return ASC_ERR_NUMERIC;
    }
    /* 4. the paper's route */
    paper_route(s, q, dq, ddq, F0, tau);
    diag[0] = active ? 1.0 : 0.0;
    diag[1] = F0;
    diag[2] = F0r;
    diag[3] = z;
    return ASC_OK;
}

void asc_destroy(void* inst) {
    law_t* L = (law_t*)inst;
    if (L == NULL) return;
    free(L->active);
    free(L);
}
