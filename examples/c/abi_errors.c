/* The C ABI's hardening, as a C caller sees it (run by scripts/ffi.sh): bad settings are
 * refused with a status, a failed re-init leaves a working controller untouched (byte for
 * byte), and zeroed, garbage or stale storage is refused instead of flown. Exits 0 if every
 * check holds; prints the first one that does not.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "bbmpc.h"

static const BbmpcVehicle vehicle = {0.42f, 0.56f, 0.5235988f, 0.5235988f, 9.80665f};
static int failures = 0, checks = 0;

static void expect(const char *what, int32_t got, int32_t want) {
    ++checks;
    if (got != want) {
        fprintf(stderr, "FAIL %s: got %d (%s), want %d (%s)\n", what, got, bbmpc_status_message(got), want,
                bbmpc_status_message(want));
        ++failures;
    }
}

/* init with one setting changed; the status. */
static int32_t init_with(BbmpcController *c, BbmpcVehicle v, BbmpcConfig cfg) { return bbmpc_controller_init(c, &v, &cfg); }

int main(void) {
    static BbmpcController ctrl, copy;
    BbmpcConfig d;
    expect("defaults", bbmpc_config_default(&d), BBMPC_OK);
    BbmpcConfig cfg;
    BbmpcVehicle veh;

    /* Settings: NaN, -inf and out-of-range values are refused. */
    cfg = d; cfg.attitude_rate_limit = NAN;
    expect("rate limit NaN", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_NON_FINITE);
    cfg = d; cfg.attitude_rate_limit = -INFINITY;
    expect("rate limit -inf", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_NON_FINITE);
    cfg = d; cfg.attitude_rate_limit = 6.0f; cfg.attitude_time_constant = 1e30f;
    expect("time constant 1e30", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_OUT_OF_RANGE);
    cfg = d; cfg.max_iterations = UINT32_MAX;
    expect("UINT32_MAX iterations", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_OUT_OF_RANGE);
    cfg = d; cfg.tolerance = 1e30f;
    expect("tolerance 1e30", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_OUT_OF_RANGE);
    cfg = d; cfg.max_thrust = 1.0f; /* below the weight, 4.1 N */
    expect("thrust below weight", init_with(&ctrl, vehicle, cfg), BBMPC_ERROR_OUT_OF_RANGE);
    veh = vehicle; veh.mass = 1e-45f;
    expect("subnormal mass", init_with(&ctrl, veh, d), BBMPC_ERROR_OUT_OF_RANGE);
    veh = vehicle; veh.max_pitch = 1e-30f;
    expect("tilt 1e-30", init_with(&ctrl, veh, d), BBMPC_ERROR_OUT_OF_RANGE);

    /* Zeroed storage is not a controller. */
    memset(&ctrl, 0, sizeof ctrl);
    const float p[3] = {0.0f, 0.0f, 1.5f}, v[3] = {0.0f, 0.0f, 0.0f}, t[3] = {2.0f, 0.0f, 1.5f};
    BbmpcCommand cmd;
    expect("zeroed storage", bbmpc_controller_update(&ctrl, p, v, t, 0.0f, 0.0f, &cmd), BBMPC_ERROR_UNINITIALIZED);

    /* A working controller survives a failed re-init byte for byte, and keeps flying. */
    cfg = d; cfg.attitude_rate_limit = 6.0f; cfg.attitude_time_constant = 0.04f;
    expect("init", init_with(&ctrl, vehicle, cfg), BBMPC_OK);
    expect("update", bbmpc_controller_update(&ctrl, p, v, t, 0.0f, 0.0f, &cmd), BBMPC_OK);
    memcpy(&copy, &ctrl, sizeof ctrl);
    BbmpcConfig bad = cfg; bad.dt = -1.0f;
    expect("failed re-init", init_with(&ctrl, vehicle, bad), BBMPC_ERROR_OUT_OF_RANGE);
    ++checks;
    if (memcmp(&copy, &ctrl, sizeof ctrl) != 0) {
        fprintf(stderr, "FAIL a failed re-init changed the controller\n");
        ++failures;
    }
    expect("update after failed re-init", bbmpc_controller_update(&ctrl, p, v, t, 0.0f, 0.0f, &cmd), BBMPC_OK);

    /* Garbage with a valid marker: the fingerprint refuses it. */
    memset(&copy, 0xA5, sizeof copy);
    memcpy(&copy, &ctrl, sizeof(uint32_t)); /* the marker only */
    expect("garbage behind a marker", bbmpc_controller_update(&copy, p, v, t, 0.0f, 0.0f, &cmd),
           BBMPC_ERROR_UNINITIALIZED);
    /* A header whose recorded settings were overwritten (stale storage): refused. */
    memcpy(&copy, &ctrl, sizeof ctrl);
    ((unsigned char *)&copy)[12] ^= 0x40; /* a byte of the recorded vehicle */
    expect("stale header", bbmpc_controller_update(&copy, p, v, t, 0.0f, 0.0f, &cmd), BBMPC_ERROR_UNINITIALIZED);
    expect("reset of garbage", bbmpc_controller_reset(&copy), BBMPC_ERROR_UNINITIALIZED);

    /* The measured attitude: NULL and out-of-range attitudes are refused and change nothing;
     * with estimation on, a slower attitude loop is learnt as a positive delay. */
    {
        const float level[2] = {0.0f, 0.0f}, wild[2] = {2.0f, 0.0f};
        memcpy(&copy, &ctrl, sizeof ctrl);
        expect("attitude NULL", bbmpc_controller_update_attitude(&ctrl, p, v, NULL, t, 0.0f, 0.0f, &cmd),
               BBMPC_ERROR_NULL_POINTER);
        expect("attitude 2 rad", bbmpc_controller_update_attitude(&ctrl, p, v, wild, t, 0.0f, 0.0f, &cmd),
               BBMPC_ERROR_OUT_OF_RANGE);
        ++checks;
        if (memcmp(&copy, &ctrl, sizeof ctrl) != 0) {
            fprintf(stderr, "FAIL a refused attitude changed the controller\n");
            ++failures;
        }
        expect("attitude", bbmpc_controller_update_attitude(&ctrl, p, v, level, t, 0.0f, 0.0f, &cmd), BBMPC_OK);
        /* A 1 s flight whose attitude follows the command 30 ms late (a pure delay). */
        static BbmpcController learner;
        BbmpcConfig est = cfg;
        est.estimation = 1;
        expect("init adaptive", init_with(&learner, vehicle, est), BBMPC_OK);
        float hist[32][2] = {{0.0f, 0.0f}}, pos[3] = {0.0f, 0.0f, 1.5f}, vel[3] = {0.0f, 0.0f, 0.0f};
        const float far[3] = {4.0f, 0.0f, 1.5f};
        float model[2] = {0.0f, 0.0f};
        const float lag = 1.0f - expf(-est.dt / 0.04f), step = 6.0f * est.dt;
        int32_t s = BBMPC_OK;
        for (int i = 0; i < 512 && s == BBMPC_OK; ++i) {
            const int late = (int)(0.03f / est.dt + 0.5f);
            const float *att = i >= late ? hist[(i - late) % 32] : level;
            s = bbmpc_controller_update_attitude(&learner, pos, vel, att, far, 0.0f, 0.0f, &cmd);
            const float c[2] = {cmd.pitch, cmd.roll};
            for (int j = 0; j < 2; ++j) {
                float d = (c[j] - model[j]) * lag;
                model[j] += d > step ? step : (d < -step ? -step : d);
                hist[i % 32][j] = model[j];
            }
            const float a = 9.80665f * tanf(hist[(i + 32 - late) % 32][0]) - 1.3333f * vel[0];
            pos[0] += est.dt * vel[0];
            vel[0] += est.dt * a;
        }
        expect("adaptive flight", s, BBMPC_OK);
        BbmpcEstimates e;
        expect("estimates", bbmpc_controller_estimates(&learner, &e), BBMPC_OK);
        ++checks;
        if (!(e.attitude_delay > 0.02f && e.attitude_delay < 0.04f)) {
            fprintf(stderr, "FAIL learnt attitude delay %g s, want ~0.03 s\n", e.attitude_delay);
            ++failures;
        }
    }

    /* The look-ahead: a straight on is passed faster than a hairpin; bad input writes nothing. */
    {
        const float here[3] = {0.0f, 0.0f, 1.5f}, rest[3] = {0.0f, 0.0f, 0.0f}, gate[3] = {3.0f, 0.0f, 1.5f};
        const float on[3] = {6.0f, 0.0f, 1.5f}, back[3] = {0.0f, 0.5f, 1.5f};
        float fast = -1.0f, slow = -1.0f, untouched = -1.0f;
        expect("passing speed, straight",
               bbmpc_controller_passing_speed(&ctrl, here, rest, gate, on, 0.0f, 0.5f, 0.0f, NAN, &fast), BBMPC_OK);
        expect("passing speed, hairpin",
               bbmpc_controller_passing_speed(&ctrl, here, rest, gate, back, 0.0f, 0.5f, 0.0f, NAN, &slow), BBMPC_OK);
        ++checks;
        if (!(fast > slow + 2.0f)) {
            fprintf(stderr, "FAIL passing speeds: straight %g, hairpin %g\n", fast, slow);
            ++failures;
        }
        expect("passing speed, zero radius",
               bbmpc_controller_passing_speed(&ctrl, here, rest, gate, on, 0.0f, 0.0f, 0.0f, NAN, &untouched),
               BBMPC_ERROR_NOT_POSITIVE);
        expect("passing speed, NULL gate",
               bbmpc_controller_passing_speed(&ctrl, here, rest, NULL, on, 0.0f, 0.5f, 0.0f, NAN, &untouched),
               BBMPC_ERROR_NULL_POINTER);
        ++checks;
        if (untouched != -1.0f) {
            fprintf(stderr, "FAIL a refused passing speed wrote its output\n");
            ++failures;
        }
    }

    if (failures) return 1;
    printf("C ABI error paths: all %d checks hold (sizeof(BbmpcController) = %u B)\n", checks, (unsigned)sizeof ctrl);
    return 0;
}
