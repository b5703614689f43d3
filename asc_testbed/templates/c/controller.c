/*
 * controller.c - my controller for asc-testbed: a PD on the plan at the actuated joints
 * (a starting point), against the C ABI of asc_controller.h (asc_testbed.include_dir()).
 *
 *   tau_m = kp (q*_j - q_j) + kd (dq*_j - dq_j)   for each motor m at joint j, N m
 *
 * q*, dq* come from the spec's plan table (one row per tick), q, dq from the observation.
 * [control.params]: kp (N m/rad), kd (N m s/rad), both required.
 *
 * Build (test_controller.py does it before each run):
 *   cc -O2 -shared -fPIC -I "$(python -c 'import asc_testbed; print(asc_testbed.include_dir())')" \
 *      controller.c -o libcontroller.so -lm
 * (or: asc-testbed build-controller controller.c)
 */
#include "asc_controller.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

typedef struct {
    const asc_spec* spec; /* valid until asc_destroy */
    int n_joints, n_act;
    double kp, kd;
    int* joint;   /* joint[m]: index in q, dq of motor m */
    int* col_q;   /* plan column of q*_j of motor m */
    int* col_dq;  /* plan column of dq*_j of motor m */
    char err[256];
} pd_t;

ASC_EXPORT int asc_abi_version(void) { return ASC_ABI_VERSION; }

static void pd_free(pd_t* c) {
    if (c == NULL) return;
    free(c->joint);
    free(c->col_q);
    free(c->col_dq);
    free(c);
}

ASC_EXPORT void* asc_create(const asc_spec* spec, char* err, int err_len) {
    double kp = asc_spec_param(spec, "kp", NAN), kd = asc_spec_param(spec, "kd", NAN);
    if (isnan(kp) || isnan(kd)) {
        snprintf(err, (size_t)err_len, "[control.params] needs kp (N m/rad) and kd (N m s/rad)");
        return NULL;
    }
    pd_t* c = calloc(1, sizeof(pd_t));
    if (c == NULL) {
        snprintf(err, (size_t)err_len, "out of memory");
        return NULL;
    }
    c->spec = spec;
    c->n_joints = spec->n_joints;
    c->n_act = spec->n_actuated;
    c->kp = kp;
    c->kd = kd;
    c->joint = calloc((size_t)c->n_act, sizeof(int));
    c->col_q = calloc((size_t)c->n_act, sizeof(int));
    c->col_dq = calloc((size_t)c->n_act, sizeof(int));
    if (c->joint == NULL || c->col_q == NULL || c->col_dq == NULL) {
        pd_free(c);
        snprintf(err, (size_t)err_len, "out of memory");
        return NULL;
    }
    for (int m = 0; m < c->n_act; ++m) {
        char name[64];
        const char* joint = spec->actuated_names[m];
        c->joint[m] = spec->actuated_joint[m];
        snprintf(name, sizeof name, "q_%s", joint);
        c->col_q[m] = asc_spec_plan_column(spec, name);
        snprintf(name, sizeof name, "dq_%s", joint);
        c->col_dq[m] = asc_spec_plan_column(spec, name);
        if (c->joint[m] < 0 || c->col_q[m] < 0 || c->col_dq[m] < 0) {
            snprintf(err, (size_t)err_len, "motor %s is not a measured joint of the plan", joint);
            pd_free(c);
            return NULL;
        }
    }
    return c;
}

ASC_EXPORT int asc_reset(void* inst, uint64_t seed) {
    (void)inst; /* this law has no state to clear */
    (void)seed;
    return ASC_OK;
}

ASC_EXPORT int asc_step(void* inst, const double* obs, int n_obs, double* tau, int n_tau,
                        double* diag, int n_diag) {
    pd_t* c = inst;
    const asc_spec* s = c->spec;
    (void)diag;
    (void)n_diag;
    if (n_obs != s->n_obs || n_tau != c->n_act) {
        snprintf(c->err, sizeof c->err, "n_obs %d, n_tau %d: expected %d, %d", n_obs, n_tau,
                 s->n_obs, c->n_act);
        return ASC_ERR_SIZE;
    }
    long row = (long)obs[ASC_OBS_TICK];
    if (row < 0 || row >= s->plan_rows) {
        snprintf(c->err, sizeof c->err, "tick %ld outside the plan table", row);
        return ASC_ERR_INPUT;
    }
    const double* plan = s->plan + row * s->plan_cols;
    const double* q = obs + ASC_OBS_Q;
    const double* dq = obs + ASC_OBS_DQ(c->n_joints);
    for (int m = 0; m < c->n_act; ++m) {
        int j = c->joint[m];
        tau[m] = c->kp * (plan[c->col_q[m]] - q[j]) + c->kd * (plan[c->col_dq[m]] - dq[j]);
    }
    return ASC_OK;
}

ASC_EXPORT void asc_destroy(void* inst) { pd_free(inst); }

ASC_EXPORT const char* asc_last_error(void* inst) { return ((pd_t*)inst)->err; }
