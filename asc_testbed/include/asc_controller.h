/*
 * asc_controller.h - the C ABI of an asc-testbed controller (ABI version 1).
 *
 * A controller is a shared library (libname.so) that exports the functions below. The
 * testbed loads it once per run (control.controller = "path/to/libname.so"), then:
 *
 *     asc_abi_version()                 must return ASC_ABI_VERSION of this header
 *     inst = asc_create(&spec, err, n)  once per run; NULL + a message in err on failure
 *     asc_reset(inst, seed)             before the run (and before every episode of the
 *                                       Gymnasium environment): clear every state
 *     asc_step(inst, obs, ..., tau, ...) at every tick i of the controller clock
 *     asc_destroy(inst)                 once, after the run (also after a failed run)
 *
 * The shape follows FMI co-simulation and generated controller code (Simulink Coder's
 * initialize / step / terminate): plain C, plain double arrays, integer return codes, one
 * instance pointer, no callbacks into the testbed, no allocation expected in asc_step.
 *
 * The clock (controller/realtime/clock.py): tick i falls at simulator step i*D
 * (D = period_s / timestep_s), t_i = i * period_s. The torques a step returns are clipped to
 * the motors' limits ([plant] torque_limit) and applied from step i*D + L on
 * (L = delay_s / timestep_s), held until the next command arrives (zero-order hold).
 *
 * Threading and lifetime: the testbed calls one instance from one thread, never two calls
 * at once; two instances of one library may live in one process (a study), so keep state in
 * the instance, not in globals. Everything the spec points to stays valid and unchanged
 * from asc_create until asc_destroy returns (a controller may keep pointers into it, e.g.
 * to the plan table). obs, tau and diag are valid only during the asc_step call.
 *
 * A crash in the library (a segmentation fault) kills the process that runs it; the
 * testbed does not catch signals. Build with:
 *
 *     asc-testbed build-controller my_law.c            (-> libmy_law.so beside it)
 *     cc -O2 -shared -fPIC -I "$(python -c 'import asc_testbed; print(asc_testbed.include_dir())')" \
 *        my_law.c -o libmy_law.so -lm
 *
 * The contract in full: docs/your-controller.md; the Python side: experiments/plugins/c_abi.py.
 */
#ifndef ASC_CONTROLLER_H
#define ASC_CONTROLLER_H

#include <stdint.h>
#include <string.h>

#define ASC_ABI_VERSION 1
/* The version of this header (controller.contract.ABI_VERSION on the Python side). A
 * library whose asc_abi_version() returns another number is refused at load time. */

/* ---- return codes of asc_reset and asc_step ------------------------------------------- */
#define ASC_OK 0
/* Any nonzero return is an error: the run stops at that tick and records
 *   "libname.so: step returned error code N at tick i, t = ... s: <asc_last_error()>".
 * The codes below are suggestions; the testbed treats every nonzero code alike. */
#define ASC_ERR_GENERIC 1
#define ASC_ERR_SIZE 2      /* n_obs, n_tau or n_diag is not what the controller expects */
#define ASC_ERR_INPUT 3     /* the observation is not usable (NaN, out of the plan table) */
#define ASC_ERR_NUMERIC 4   /* the law has no finite answer (a singularity) */

/* ---- the flat observation (controller/contract.py OBS_LAYOUT) --------------------------
 * index                                  size        what (SI units)
 * ASC_OBS_TICK                           1           tick i (a whole number stored as double)
 * ASC_OBS_T                              1           t = i * period_s, s
 * ASC_OBS_Q                              nj          measured joint angles ([sensors]), rad,
 *                                                    in the order of spec->joint_names
 * ASC_OBS_DQ(nj)                         nj          measured joint rates, rad/s
 * ASC_OBS_WRENCH(nj)                     6           (fx, fy, mz) at B (arm L's wrist), then
 *                                                    at D (arm R's): the force and moment the
 *                                                    object side exerts on link 2, world
 *                                                    frame, N and N m (the paper's lambda)
 * ASC_OBS_TAU_APPLIED(nj)                na          torques applied during the step before
 *                                                    the tick (after clip and delay), N m
 * ASC_OBS_Q_TRUE(nj, na)                 nj          true angles, rad   (privileged only)
 * ASC_OBS_DQ_TRUE(nj, na)                nj          true rates, rad/s  (privileged only)
 * (nj = spec->n_joints, na = spec->n_actuated; total ASC_OBS_SIZE(nj, na, privileged)) */
#define ASC_OBS_TICK 0
#define ASC_OBS_T 1
#define ASC_OBS_Q 2
#define ASC_OBS_DQ(nj) (2 + (nj))
#define ASC_OBS_WRENCH(nj) (2 + 2 * (nj))
#define ASC_OBS_TAU_APPLIED(nj) (8 + 2 * (nj))
#define ASC_OBS_Q_TRUE(nj, na) (8 + 2 * (nj) + (na))
#define ASC_OBS_DQ_TRUE(nj, na) (8 + 3 * (nj) + (na))
#define ASC_OBS_SIZE(nj, na, privileged) (8 + 2 * (nj) + (na) + ((privileged) ? 2 * (nj) : 0))

/* ---- what a controller is given once (controller.contract.ControllerSpec) ------------- */
typedef struct asc_spec {
    int abi_version;
    /* ASC_ABI_VERSION of the testbed that filled this struct. */

    int n_joints;
    const char* const* joint_names;
    /* The measured joints, in the order of the observation's q and dq
     * (the paper's pair: "L1" "L2" "L3" "R1" "R2" "R3"). */

    int n_actuated;
    const char* const* actuated_names;
    /* The motors, in the order of the torques asc_step writes (control.actuated). */
    const int* actuated_joint;
    /* actuated_joint[m]: the index in joint_names of motor m (-1: not a measured joint). */

    double period_s;
    /* Control period, s (1 / control.rate_hz; the simulator's timestep at rate 0). */
    double delay_s;
    /* Transport delay of the torques, s (control.delay_s). */
    double timestep_s;
    /* The simulator's timestep, s. */

    int n_system;
    const char* const* system_names;
    const double* system_values;
    /* The model's parameters ([system] with the derived a3 and I3), SI units: a0 a1 a2 b1 b2
     * b3 a3 (m), m1 m2 m3 (kg), g (m/s^2), I3 (kg m^2). Look one up with asc_spec_system. */

    int n_trajectory;
    const char* const* trajectory_names;
    const double* trajectory_values;
    /* [trajectory], flattened: "start[0]" "start[1]" "start[2]" (x_p, y_p in m, theta_b in
     * rad), "velocity[0..2]" (m/s, m/s, rad/s), "duration" (s), "elbows[0]" "elbows[1]"
     * (sigma_L, sigma_R = +1 or -1). */

    int n_params;
    const char* const* param_names;
    const double* param_values;
    /* The numeric entries of the scenario's [control.params]: a number as is, a boolean as
     * 1.0 (true) or 0.0 (false), a list flattened element by element as "name[0]",
     * "name[1]", ... (its numbers and booleans; its strings go to string_params). */

    int n_string_params;
    const char* const* string_param_names;
    const char* const* string_param_values;
    /* The string entries of [control.params] (UTF-8, NUL-terminated); a list's strings as
     * "name[i]". */

    int plan_rows;
    int plan_cols;
    const double* plan;
    /* The planned motion at every tick time, row-major: plan[i * plan_cols + c] is column c
     * at tick i (t = i * period_s). plan_rows covers every tick of the run. */
    const char* const* plan_columns;
    /* Column names: "t" (s), then for each joint and then for x, y, theta_b of the object
     * its planned value, rate and acceleration: "q_L1" "dq_L1" "ddq_L1" ... "q_x" "dq_x"
     * "ddq_x" "q_y" ... "ddq_theta_b" (rad, rad/s, rad/s^2; m, m/s, m/s^2). */

    int n_obs;
    /* Length of the flat observation (ASC_OBS_SIZE). */
    int privileged;
    /* 1: the observation also holds q_true and dq_true (control.privileged). */
    uint64_t seed;
    /* The seed asc_reset is given ([sensors] seed), for a controller's own noise. */
} asc_spec;

/* ---- exported functions -------------------------------------------------------------- */
#if defined(_WIN32)
#define ASC_EXPORT __declspec(dllexport)
#else
#define ASC_EXPORT __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

ASC_EXPORT int asc_abi_version(void);
/* Return ASC_ABI_VERSION (the header the library was compiled with). Required. */

ASC_EXPORT void* asc_create(const asc_spec* spec, char* err, int err_len);
/* Create an instance for one run. On failure return NULL and write a one-line reason
 * (NUL-terminated, at most err_len bytes with the NUL) into err; the run is refused with
 * "libname.so: asc_create failed: <reason>". Required. */

ASC_EXPORT int asc_reset(void* inst, uint64_t seed);
/* Clear every state of the instance (called before each run). ASC_OK or an error code.
 * Required. */

ASC_EXPORT int asc_step(void* inst, const double* obs, int n_obs, double* tau, int n_tau,
                        double* diag, int n_diag);
/* One tick: read obs[0 .. n_obs-1] (the layout above), write the torques of every motor,
 * tau[0 .. n_tau-1] in N m in the order of spec->actuated_names, and the diagnostics
 * diag[0 .. n_diag-1] (n_diag = asc_n_diagnostics). The testbed fills tau and diag with NaN
 * before the call: a torque left unwritten fails the run ("step returned a non-finite
 * torque"), a diagnostic left unwritten is recorded as NaN. Return ASC_OK, or an error code
 * (the run stops). Do not allocate, print or block here: at 1 kHz a tick of the native path
 * costs about a microsecond besides MuJoCo. Required. */

ASC_EXPORT void asc_destroy(void* inst);
/* Release the instance (called exactly once per successful asc_create). Required. */

ASC_EXPORT int asc_n_diagnostics(void* inst);
ASC_EXPORT const char* asc_diagnostic_name(void* inst, int i);
/* Optional (both or neither): the number of diagnostic values asc_step writes and their
 * names (valid until asc_destroy), recorded as columns diag_<name>; the name "active"
 * (nonzero while the controller's ASC method acts) marks the neighbourhood in the
 * recording. Called once after asc_create. */

ASC_EXPORT const char* asc_last_error(void* inst);
/* Optional: a one-line description of the last nonzero return of asc_reset or asc_step
 * (NULL or "" for none), appended to the run's error. */

#ifdef __cplusplus
}
#endif

/* ---- helpers for reading the spec (header-only) --------------------------------------- */

static inline int asc_spec_index(int n, const char* const* names, const char* name) {
    /* The index of name in names[0 .. n-1], or -1. */
    for (int i = 0; i < n; ++i)
        if (names[i] != NULL && strcmp(names[i], name) == 0) return i;
    return -1;
}

static inline int asc_spec_joint(const asc_spec* s, const char* name) {
    /* The index of joint name in the observation's q and dq, or -1. */
    return asc_spec_index(s->n_joints, s->joint_names, name);
}

static inline double asc_spec_system(const asc_spec* s, const char* name, double fallback) {
    /* [system] value name, or fallback if the spec has none. */
    int i = asc_spec_index(s->n_system, s->system_names, name);
    return i < 0 ? fallback : s->system_values[i];
}

static inline double asc_spec_trajectory(const asc_spec* s, const char* name, double fallback) {
    /* [trajectory] value name (e.g. "elbows[0]"), or fallback. */
    int i = asc_spec_index(s->n_trajectory, s->trajectory_names, name);
    return i < 0 ? fallback : s->trajectory_values[i];
}

static inline double asc_spec_param(const asc_spec* s, const char* name, double fallback) {
    /* Numeric [control.params] entry name (e.g. "kp", "window[0]"), or fallback. */
    int i = asc_spec_index(s->n_params, s->param_names, name);
    return i < 0 ? fallback : s->param_values[i];
}

static inline const char* asc_spec_string_param(const asc_spec* s, const char* name) {
    /* String [control.params] entry name, or NULL. */
    int i = asc_spec_index(s->n_string_params, s->string_param_names, name);
    return i < 0 ? NULL : s->string_param_values[i];
}

static inline int asc_spec_plan_column(const asc_spec* s, const char* name) {
    /* The index of plan column name (e.g. "q_R1"), or -1. */
    return asc_spec_index(s->plan_cols, s->plan_columns, name);
}

#endif /* ASC_CONTROLLER_H */
