/* The controller compiled in (@DESCRIPTION@): --controller on flies it in the loop as
 * slosh-ocp simulate --controller does. u = driver + u_c, u_c = @MODEL@_control(t, x, xc) saturated;
 * continuous: @MODEL@_closed_step integrates spacecraft and controller states together (the law at
 * every RK4 stage); sampled: u_c from the state at each sample instant, held over the steps that
 * follow, the controller states advanced by SAMPLE_TIME times their rate there. */
#define HAS_CONTROLLER 1
#define NC @NC@
#define SAMPLED @SAMPLED@
static const double SAMPLE_TIME = @SAMPLE_TIME@; /* s; 0: continuous */

/* The saturated command uc (6) and the controller states' rate (NC) at t, x, xc. */
static int control_at(double t, const casadi_real *x, const casadi_real *xc, casadi_real *uc, casadi_real *rate) {
    const casadi_real *arg[@MACRO@_CONTROL_SZ_ARG];
    casadi_real *res[@MACRO@_CONTROL_SZ_RES];
    casadi_int iw[@MACRO@_CONTROL_SZ_IW];
    casadi_real w[@MACRO@_CONTROL_SZ_W];
    casadi_real time = t;
    arg[0] = &time; arg[1] = x; arg[2] = xc;
    res[0] = uc; res[1] = rate;
    return @MODEL@_control(arg, res, iw, w, 0);
}

/* One RK4 step of z = [x, xc] from t: the open-loop step under the held command (sampled), or the
 * closed-loop step (continuous). */
static int closed_step(casadi_real *z, double t, const casadi_real *u0, const casadi_real *um,
                       const casadi_real *u1, const casadi_real *p, double dt) {
    casadi_real z_next[@MACRO@_NX + NC];
#if SAMPLED
    const casadi_real *arg[@MACRO@_STEP_SZ_ARG];
    casadi_real *res[@MACRO@_STEP_SZ_RES];
    casadi_int iw[@MACRO@_STEP_SZ_IW];
    casadi_real w[@MACRO@_STEP_SZ_W];
    casadi_real step_dt = dt;
    int j;
    (void)t;
    arg[0] = z; arg[1] = u0; arg[2] = um; arg[3] = u1; arg[4] = p; arg[5] = &step_dt;
    res[0] = z_next;
    if (@MODEL@_step(arg, res, iw, w, 0)) return 1;
    for (j = 0; j < @MACRO@_NX; j++) z[j] = z_next[j];
#else
    const casadi_real *arg[@MACRO@_CLOSED_STEP_SZ_ARG];
    casadi_real *res[@MACRO@_CLOSED_STEP_SZ_RES];
    casadi_int iw[@MACRO@_CLOSED_STEP_SZ_IW];
    casadi_real w[@MACRO@_CLOSED_STEP_SZ_W];
    casadi_real time = t, step_dt = dt;
    int j;
    arg[0] = z; arg[1] = &time; arg[2] = u0; arg[3] = um; arg[4] = u1; arg[5] = p; arg[6] = &step_dt;
    res[0] = z_next;
    if (@MODEL@_closed_step(arg, res, iw, w, 0)) return 1;
    for (j = 0; j < @MACRO@_NX + NC; j++) z[j] = z_next[j];
#endif
    return 0;
}

/* RK4 steps per sample (1 for a continuous controller). */
static long steps_per_sample(double dt) {
    return SAMPLED ? (long)floor(SAMPLE_TIME / dt + 0.5) : 1;
}

/* A sampled controller needs whole steps per sample and whole samples per run: 0, or exit status 2. */
static int check_sampling(double dt, long steps) {
    long m = steps_per_sample(dt);
    if (!SAMPLED) return 0;
    if (m < 1 || fabs((double)m * dt - SAMPLE_TIME) > 1e-9 * SAMPLE_TIME)
        return fail_number("--dt", dt, "must divide the controller's sample_time into whole steps (s)");
    if (steps % m)
        return fail_number("--duration", dt * (double)steps, "must be a whole number of the controller's sample_time (s)");
    return 0;
}

/* The closed loop from rest (after check_sampling); prints the rows as run() does. Returns 0 on success. */
static int run_closed(const Profile *pr, int axis, double dt, long steps, const casadi_real *p) {
    casadi_real z[@MACRO@_NX + NC], y[@MACRO@_NY], u0[6], um[6], u1[6], u[6], uc[6] = {0, 0, 0, 0, 0, 0};
    casadi_real rate[NC + 1];
    long k, per_sample = steps_per_sample(dt);
    int j;
    for (j = 0; j < @MACRO@_NX + NC; j++) z[j] = 0.0;
    for (k = 0; k <= steps; k++) {
        double t = dt * (double)k;
        driver_inputs(pr, axis, dt, k, steps, u0, um, u1);
        if (!SAMPLED || (k < steps && k % per_sample == 0)) {
            if (control_at(t, z, z + @MACRO@_NX, uc, rate)) return 1;
            if (SAMPLED) for (j = 0; j < NC; j++) z[@MACRO@_NX + j] += SAMPLE_TIME * rate[j];
        }
        for (j = 0; j < 6; j++) u[j] = u0[j] + uc[j];
        if (outputs_at(z, u, p, y)) return 1;
        print_row(t, z, y);
        if (k == steps) break;
        for (j = 0; j < 6; j++) {
            if (SAMPLED) { u0[j] += uc[j]; um[j] += uc[j]; u1[j] += uc[j]; }
        }
        if (closed_step(z, t, u0, um, u1, p, dt)) return 1;
    }
    return 0;
}
