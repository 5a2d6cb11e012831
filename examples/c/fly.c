/* Flies the paper's forward-sideways maneuver (-2,-2,1.5) -> (2,1,1.5) with the bbmpc C ABI
 * against a simple integrated plant: translational dynamics with linear drag and an attitude
 * loop that tracks the command at 6 rad/s with a 40 ms lag; then again in a 1 m/s crosswind
 * with online estimation on. Exits 0 if both flights arrive within 5 cm, stay, and never
 * exceed the tilt limit, and the estimator found the wind.
 *
 * Build (see README): cc -std=c99 -Wall -Wextra -Werror examples/c/fly.c \
 *   -Icrates/bbmpc-ffi/include crates/bbmpc-ffi/target/release/libbbmpc_ffi.a -lm
 */
#include <math.h>
#include <stdio.h>

#include "bbmpc.h"

static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

static float track(float angle, float cmd, float tau, float rate, float h) {
    float step = (cmd - angle) * (1.0f - expf(-h / tau));
    return angle + clampf(step, -rate * h, rate * h);
}

static const BbmpcVehicle vehicle = {0.42f, 0.56f, 0.5235988f, 0.5235988f, 9.80665f};

/* One flight in a wind of (wind_x, wind_y) m/s; 0 on success. */
static int fly(int estimation, float wind_x, float wind_y) {
    static BbmpcController ctrl; /* caller-owned; static storage, no heap */
    BbmpcConfig config;
    int32_t s = bbmpc_config_default(&config);
    config.attitude_rate_limit = 6.0f;     /* compensate the inner loop's finite rotation */
    config.attitude_time_constant = 0.04f;
    config.estimation = (uint32_t)estimation;
    if (s == BBMPC_OK) s = bbmpc_controller_init(&ctrl, &vehicle, &config);
    if (s != BBMPC_OK) {
        fprintf(stderr, "init: %s\n", bbmpc_status_message(s));
        return 1;
    }
    /* A bad measurement is rejected with a status and changes nothing. */
    {
        const float bad[3] = {NAN, 0.0f, 0.0f}, zero[3] = {0.0f, 0.0f, 0.0f};
        BbmpcCommand unused;
        if (bbmpc_controller_update(&ctrl, bad, zero, zero, 0.0f, 0.0f, &unused) != BBMPC_ERROR_NON_FINITE) {
            fprintf(stderr, "expected BBMPC_ERROR_NON_FINITE\n");
            return 1;
        }
    }

    float p[3] = {-2.0f, -2.0f, 1.5f}, v[3] = {0.0f, 0.0f, 0.0f};
    const float target[3] = {2.0f, 1.0f, 1.5f};
    float pitch = 0.0f, roll = 0.0f;
    const float k = vehicle.drag_coefficient / vehicle.mass, g = vehicle.g;
    const int substeps = 4;
    const float h = config.dt / (float)substeps;
    float arrival = -1.0f, max_dist_late = 0.0f, max_tilt = 0.0f;
    for (int tick = 0; tick < 6 * 512; ++tick) {
        BbmpcCommand cmd;
        s = bbmpc_controller_update(&ctrl, p, v, target, 0.0f, 0.0f, &cmd);
        if (s != BBMPC_OK) {
            fprintf(stderr, "update: %s\n", bbmpc_status_message(s));
            return 1;
        }
        max_tilt = fmaxf(max_tilt, fmaxf(fabsf(cmd.pitch), fabsf(cmd.roll)));
        for (int i = 0; i < substeps; ++i) {
            pitch = track(pitch, cmd.pitch, 0.04f, 6.0f, h);
            roll = track(roll, cmd.roll, 0.04f, 6.0f, h);
            const float f = cmd.thrust / vehicle.mass;
            const float a[3] = {f * cosf(roll) * sinf(pitch) - k * (v[0] - wind_x),
                                f * sinf(roll) - k * (v[1] - wind_y),
                                f * cosf(roll) * cosf(pitch) - g - k * v[2]};
            for (int j = 0; j < 3; ++j) {
                p[j] += h * v[j] + 0.5f * h * h * a[j];
                v[j] += h * a[j];
            }
        }
        const float dx = p[0] - target[0], dy = p[1] - target[1];
        const float dist = sqrtf(dx * dx + dy * dy);
        const float t = (float)(tick + 1) * config.dt;
        if (arrival < 0.0f && dist <= 0.05f) arrival = t;
        if (t > 5.0f) max_dist_late = fmaxf(max_dist_late, dist);
    }
    printf("arrival %.3f s, final position (%.3f, %.3f, %.3f), max distance in the last second %.3f m\n",
           (double)arrival, (double)p[0], (double)p[1], (double)p[2], (double)max_dist_late);
    if (arrival < 0.0f || arrival > 2.5f || max_dist_late > 0.05f || max_tilt > vehicle.max_pitch + 1e-6f) {
        fprintf(stderr, "FAILED\n");
        return 1;
    }
    BbmpcEstimates e;
    s = bbmpc_controller_estimates(&ctrl, &e);
    if (estimation) {
        /* The wind shows as a disturbance of drag rate x wind speed. */
        printf("estimated disturbance (%.3f, %.3f) m/s^2 (wind x k: (%.3f, %.3f)), hover thrust %.3f N\n",
               (double)e.disturbance[0], (double)e.disturbance[1], (double)(k * wind_x),
               (double)(k * wind_y), (double)e.hover_thrust);
        if (s != BBMPC_OK || fabsf(e.disturbance[0] - k * wind_x) > 0.1f ||
            fabsf(e.disturbance[1] - k * wind_y) > 0.1f) {
            fprintf(stderr, "FAILED: estimates\n");
            return 1;
        }
    } else if (s != BBMPC_ERROR_OUT_OF_RANGE) {
        fprintf(stderr, "FAILED: estimates without estimation\n");
        return 1;
    }
    return 0;
}

int main(void) {
    if (fly(0, 0.0f, 0.0f) != 0 || fly(1, 0.0f, 1.0f) != 0) return 1;
    printf("ok\n");
    return 0;
}
