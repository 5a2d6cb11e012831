/* Flies the paper's forward-sideways maneuver (-2,-2,1.5) -> (2,1,1.5) with the bbmpc C ABI
 * against a simple integrated plant: translational dynamics with linear drag and an attitude
 * loop that tracks the command at 6 rad/s with a 40 ms lag. Exits 0 if the vehicle arrives
 * within 5 cm, stays, and never exceeds the tilt limit.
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

int main(void) {
    static BbmpcController ctrl; /* caller-owned; static storage, no heap */
    const BbmpcVehicle vehicle = {0.42f, 0.56f, 0.5235988f, 0.5235988f, 9.80665f};
    BbmpcConfig config;
    int32_t s = bbmpc_config_default(&config);
    config.attitude_rate_limit = 6.0f;     /* compensate the inner loop's finite rotation */
    config.attitude_time_constant = 0.04f;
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
            const float a[3] = {f * cosf(roll) * sinf(pitch) - k * v[0], f * sinf(roll) - k * v[1],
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
    printf("ok\n");
    return 0;
}
