/* A closed-loop flight of the bbmpc C ABI against a small plant, written so that it computes
 * the same bits on every IEEE-754 single-precision machine: the plant uses only + - * / (its
 * sin/cos are fixed polynomials, no C library math) and the build turns off FMA contraction.
 * Built for the host and for the Cortex-M4F (see scripts/mcu.sh); both print the same lines.
 */
#ifndef BBMPC_MCU_FLIGHT_H
#define BBMPC_MCU_FLIGHT_H

#include <stdint.h>

/* Cost of each update in the units of `flight_clock` (host: none). */
typedef struct {
    uint32_t updates;
    uint64_t total;
    uint32_t min;
    uint32_t max;
    uint64_t phase_total[3]; /* accelerate, brake, hold */
    uint32_t phase_updates[3];
    uint32_t phase_max[3];
} FlightCost;

typedef struct {
    uint32_t hash;          /* FNV-1a over every command's bits and the final state */
    uint32_t samples[8][4]; /* pitch, roll, thrust bits and phase at 8 ticks */
    float final_position[3];
    float final_distance;   /* to the last target [m] */
    int32_t status;         /* first non-OK status, or 0 */
} FlightResult;

/* A clock that the platform reads around each update (SysTick on the MCU, 0 on the host);
 * `flight_clock_elapsed(start, end)` turns two readings into elapsed units. */
uint32_t flight_clock(void);
uint32_t flight_clock_elapsed(uint32_t start, uint32_t end);

/* Flies the waypoint sequence; `estimation` switches the online estimator on. */
void flight_run(int estimation, FlightResult *result, FlightCost *cost);

/* Races for 3,072 ticks through a ring of six gates with the compensated controller: each tick
 * the look-ahead chooses the passing speed (`bbmpc_controller_passing_speed`) and the update
 * flies through the gate at it. `cost` counts each whole racing tick (look-ahead and update),
 * `update_cost` the update alone. */
void flight_race(FlightResult *result, FlightCost *cost, FlightCost *update_cost);

/* Prints the lines both builds must agree on (prefix "bits"). */
void flight_print(const char *name, const FlightResult *result);

#endif
