/* See flight.h. Three moves of 2 s each at 512 Hz (3,072 updates): with transition
 * compensation on (rate-limited inner loop, 6 rad/s and 40 ms) and a plant whose attitude
 * loop has exactly that response, so each move accelerates, brakes and holds. The adaptive
 * flight's loop turns the tilt as one rotation (the rate limit bounds the norm of the
 * (pitch, roll) rate, as an SO(3) attitude controller does), and its controller knows it
 * (attitude_coupled). */
#include "flight.h"

#include <math.h>
#include <stdio.h>
#include <stdint.h>

#include "bbmpc.h"

#ifndef TICKS_PER_MOVE
#define TICKS_PER_MOVE 1024
#endif
#define MOVES 3
#define SUBSTEPS 4

static const BbmpcVehicle vehicle = {0.42f, 0.56f, 0.5235988f, 0.5235988f, 9.80665f};
static const float targets[MOVES][3] = {{2.0f, 1.0f, 1.5f}, {-1.0f, 2.5f, 2.0f}, {0.5f, -2.0f, 1.5f}};

/* Polynomials good to ~1e-7 for |x| <= 0.6 rad (the plant never tilts further); only the
 * determinism matters here, not the last digit. */
static float plant_sin(float x) {
    const float x2 = x * x;
    return x * (1.0f - x2 / 6.0f * (1.0f - x2 / 20.0f * (1.0f - x2 / 42.0f * (1.0f - x2 / 72.0f))));
}
static float plant_cos(float x) {
    const float x2 = x * x;
    return 1.0f - x2 / 2.0f * (1.0f - x2 / 12.0f * (1.0f - x2 / 30.0f * (1.0f - x2 / 56.0f * (1.0f - x2 / 90.0f))));
}
static float clampf(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }

static uint32_t fnv1a(uint32_t h, uint32_t word) {
    for (int i = 0; i < 4; ++i) {
        h ^= (word >> (8 * i)) & 0xffu;
        h *= 16777619u;
    }
    return h;
}
static uint32_t bits(float x) {
    union {
        float f;
        uint32_t u;
    } c = {x};
    return c.u;
}

static void cost_add(FlightCost *cost, uint32_t units, uint32_t phase) {
    if (cost->updates == 0 || units < cost->min) cost->min = units;
    if (units > cost->max) cost->max = units;
    cost->updates += 1;
    cost->total += units;
    if (phase < 3) {
        cost->phase_total[phase] += units;
        cost->phase_updates[phase] += 1;
        if (units > cost->phase_max[phase]) cost->phase_max[phase] = units;
    }
}

void flight_run(int estimation, FlightResult *result, FlightCost *cost) {
    static BbmpcController ctrl; /* caller-owned storage, no heap */
    BbmpcConfig config;
    *result = (FlightResult){.hash = 2166136261u};
    *cost = (FlightCost){0};
    int32_t s = bbmpc_config_default(&config);
    config.attitude_rate_limit = 6.0f;
    config.attitude_time_constant = 0.04f;
    config.estimation = (uint32_t)estimation;
    config.attitude_coupled = (uint32_t)estimation;
    if (s == BBMPC_OK) s = bbmpc_controller_init(&ctrl, &vehicle, &config);
    if (s != BBMPC_OK) {
        result->status = s;
        return;
    }
    const float h = config.dt / (float)SUBSTEPS, tau = 0.04f, rate = 6.0f;
    const float k = vehicle.drag_coefficient / vehicle.mass, g = vehicle.g;
    const float wind[2] = {0.6f, -0.4f}; /* a light breeze, so the estimator has work */
    /* 1 - exp(-h/tau) by its series (h/tau ~ 0.012). */
    const float x = h / tau;
    const float lag = x * (1.0f - x / 2.0f * (1.0f - x / 3.0f * (1.0f - x / 4.0f)));
    float p[3] = {-2.0f, -2.0f, 1.5f}, v[3] = {0.0f, 0.0f, 0.0f};
    float pitch = 0.0f, roll = 0.0f;
    for (int tick = 0; tick < MOVES * TICKS_PER_MOVE; ++tick) {
        const float *target = targets[tick / TICKS_PER_MOVE];
        BbmpcCommand cmd;
        const uint32_t start = flight_clock();
        /* The adaptive flight feeds back the measured attitude (heading frame: yaw is 0). */
        const float attitude[2] = {pitch, roll};
        s = estimation ? bbmpc_controller_update_attitude(&ctrl, p, v, attitude, target, 0.0f, 0.0f, &cmd)
                       : bbmpc_controller_update(&ctrl, p, v, target, 0.0f, 0.0f, &cmd);
        const uint32_t end = flight_clock();
        if (s != BBMPC_OK) {
            result->status = s;
            return;
        }
        cost_add(cost, flight_clock_elapsed(start, end), cmd.phase);
        const uint32_t words[7] = {bits(cmd.pitch), bits(cmd.roll),  bits(cmd.thrust),  bits(cmd.eta),
                                   cmd.phase,        cmd.critical_axis, cmd.iterations};
        for (int i = 0; i < 7; ++i) result->hash = fnv1a(result->hash, words[i]);
        if (tick % (MOVES * TICKS_PER_MOVE / 8) == 0) {
            uint32_t *sample = result->samples[tick / (MOVES * TICKS_PER_MOVE / 8)];
            sample[0] = words[0];
            sample[1] = words[1];
            sample[2] = words[2];
            sample[3] = cmd.phase;
        }
        for (int i = 0; i < SUBSTEPS; ++i) {
            float dp = (cmd.pitch - pitch) * lag, dr = (cmd.roll - roll) * lag;
            if (estimation) {
                const float n = sqrtf(dp * dp + dr * dr), most = rate * h;
                if (n > most) {
                    dp *= most / n;
                    dr *= most / n;
                }
            } else {
                dp = clampf(dp, -rate * h, rate * h);
                dr = clampf(dr, -rate * h, rate * h);
            }
            pitch += dp;
            roll += dr;
            const float f = cmd.thrust / vehicle.mass;
            const float cr = plant_cos(roll);
            const float a[3] = {f * cr * plant_sin(pitch) - k * (v[0] - wind[0]),
                                f * plant_sin(roll) - k * (v[1] - wind[1]),
                                f * cr * plant_cos(pitch) - g - k * v[2]};
            for (int j = 0; j < 3; ++j) {
                p[j] += h * v[j] + 0.5f * h * h * a[j];
                v[j] += h * a[j];
            }
        }
    }
    const float *last = targets[MOVES - 1];
    for (int j = 0; j < 3; ++j) {
        result->final_position[j] = p[j];
        result->hash = fnv1a(result->hash, bits(p[j]));
        result->hash = fnv1a(result->hash, bits(v[j]));
    }
    const float dx = p[0] - last[0], dy = p[1] - last[1];
    result->final_distance = dx * dx + dy * dy; /* squared; printed as such (no sqrtf) */
}

/* Six gates on a 3 m circle at 1.5 m, passed within 0.5 m, for 6 s (3,072 ticks: the
 * flight passes each once). The plant is the compensated flight's, without the breeze. */
#define GATES 6
#define RACE_TICKS 3072
static const float gates[GATES][3] = {{3.0f, 0.0f, 1.5f},   {1.5f, 2.598076f, 1.5f},   {-1.5f, 2.598076f, 1.5f},
                                      {-3.0f, 0.0f, 1.5f},  {-1.5f, -2.598076f, 1.5f}, {1.5f, -2.598076f, 1.5f}};

void flight_race(FlightResult *result, FlightCost *cost, FlightCost *update_cost) {
    static BbmpcController ctrl;
    BbmpcConfig config;
    *result = (FlightResult){.hash = 2166136261u};
    *cost = (FlightCost){0};
    *update_cost = (FlightCost){0};
    int32_t s = bbmpc_config_default(&config);
    config.attitude_rate_limit = 6.0f;
    config.attitude_time_constant = 0.04f;
    if (s == BBMPC_OK) s = bbmpc_controller_init(&ctrl, &vehicle, &config);
    if (s != BBMPC_OK) {
        result->status = s;
        return;
    }
    const float h = config.dt / (float)SUBSTEPS, tau = 0.04f, rate = 6.0f, radius = 0.5f;
    const float k = vehicle.drag_coefficient / vehicle.mass, g = vehicle.g;
    const float x = h / tau;
    const float lag = x * (1.0f - x / 2.0f * (1.0f - x / 3.0f * (1.0f - x / 4.0f)));
    float p[3] = {3.0f, -3.0f, 1.5f}, v[3] = {0.0f, 0.0f, 0.0f};
    float pitch = 0.0f, roll = 0.0f, speed = NAN;
    int gate = 0;
    uint32_t passed = 0;
    for (int tick = 0; tick < RACE_TICKS; ++tick) {
        const float *target = gates[gate], *next = gates[(gate + 1) % GATES];
        BbmpcCommand cmd;
        const uint32_t start = flight_clock();
        s = bbmpc_controller_passing_speed(&ctrl, p, v, target, next, 0.0f, radius, 0.0f, speed, &speed);
        const uint32_t chosen = flight_clock();
        if (s == BBMPC_OK) s = bbmpc_controller_update(&ctrl, p, v, target, speed, 0.0f, &cmd);
        const uint32_t end = flight_clock();
        if (s != BBMPC_OK) {
            result->status = s;
            return;
        }
        cost_add(cost, flight_clock_elapsed(start, end), cmd.phase);
        cost_add(update_cost, flight_clock_elapsed(chosen, end), cmd.phase);
        const uint32_t words[8] = {bits(cmd.pitch), bits(cmd.roll),     bits(cmd.thrust),  bits(cmd.eta),
                                   bits(speed),     cmd.phase,          cmd.critical_axis, cmd.iterations};
        for (int i = 0; i < 8; ++i) result->hash = fnv1a(result->hash, words[i]);
        if (tick % (RACE_TICKS / 8) == 0) {
            uint32_t *sample = result->samples[tick / (RACE_TICKS / 8)];
            sample[0] = words[0];
            sample[1] = words[1];
            sample[2] = bits(speed);
            sample[3] = (uint32_t)gate;
        }
        for (int i = 0; i < SUBSTEPS; ++i) {
            const float dp = clampf((cmd.pitch - pitch) * lag, -rate * h, rate * h);
            const float dr = clampf((cmd.roll - roll) * lag, -rate * h, rate * h);
            pitch += dp;
            roll += dr;
            const float f = cmd.thrust / vehicle.mass;
            const float cr = plant_cos(roll);
            const float a[3] = {f * cr * plant_sin(pitch) - k * v[0], f * plant_sin(roll) - k * v[1],
                                f * cr * plant_cos(pitch) - g - k * v[2]};
            for (int j = 0; j < 3; ++j) {
                p[j] += h * v[j] + 0.5f * h * h * a[j];
                v[j] += h * a[j];
            }
        }
        /* Through the gate: within its radius (squared, no sqrtf), on to the next one, whose
         * look-ahead starts afresh. */
        const float dx = p[0] - target[0], dy = p[1] - target[1], dz = p[2] - target[2];
        if (dx * dx + dy * dy + dz * dz <= radius * radius) {
            gate = (gate + 1) % GATES;
            speed = NAN;
            passed += 1;
        }
    }
    for (int j = 0; j < 3; ++j) {
        result->final_position[j] = p[j];
        result->hash = fnv1a(result->hash, bits(p[j]));
        result->hash = fnv1a(result->hash, bits(v[j]));
    }
    result->hash = fnv1a(result->hash, passed);
    result->final_distance = (float)passed; /* gates passed, for the report */
}

void flight_print(const char *name, const FlightResult *r) {
    printf("bits %s status %ld hash %08lx final %08lx %08lx %08lx\n", name, (long)r->status,
           (unsigned long)r->hash, (unsigned long)bits(r->final_position[0]),
           (unsigned long)bits(r->final_position[1]), (unsigned long)bits(r->final_position[2]));
    for (int i = 0; i < 8; ++i)
        printf("bits %s sample %d %08lx %08lx %08lx %lu\n", name, i, (unsigned long)r->samples[i][0],
               (unsigned long)r->samples[i][1], (unsigned long)r->samples[i][2], (unsigned long)r->samples[i][3]);
}
