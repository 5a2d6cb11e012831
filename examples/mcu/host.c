/* The host build of the MCU flight: same flight, no clock; prints the "bits" lines the
 * Cortex-M4F run must match. */
#include <stdio.h>

#include "flight.h"

uint32_t flight_clock(void) { return 0; }
uint32_t flight_clock_elapsed(uint32_t start, uint32_t end) { return end - start; }

int main(void) {
    FlightResult r[3];
    FlightCost c, u;
    flight_run(0, &r[0], &c);
    flight_run(1, &r[1], &c);
    flight_race(&r[2], &c, &u);
    flight_print("compensated", &r[0]);
    flight_print("adaptive", &r[1]);
    flight_print("racing", &r[2]);
    printf("host final squared distance %.6f / %.6f m^2; racing: %.0f gates passed\n", (double)r[0].final_distance,
           (double)r[1].final_distance, (double)r[2].final_distance);
    return r[0].status != 0 || r[1].status != 0 || r[2].status != 0;
}
