/* Bare-metal Cortex-M4F start-up and measurement for the MCU flight (flight.c): own vector
 * table and reset handler, FPU on, SysTick as the clock, output and exit code through
 * semihosting (newlib's rdimon). Run in QEMU with `-icount shift=7`, where the virtual clock
 * advances a fixed time per instruction, so SysTick counts instructions; the ratio is
 * calibrated below on a loop of known length (QEMU models no cycle counter). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "flight.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;
extern void __libc_init_array(void);
extern void initialise_monitor_handles(void);
int main(void);

#define REG(addr) (*(volatile uint32_t *)(addr))
#define SCB_CPACR REG(0xE000ED88u)
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define STACK_PAINT 0xC0FFEE11u

/* crti/crtn are not linked (-nostartfiles); there are no constructors to run. */
void _init(void) {}
void _fini(void) {}

void reset_handler(void) {
    SCB_CPACR |= 0xFu << 20; /* CP10/CP11 full access: the FPU */
    __asm volatile("dsb\n isb" ::: "memory");
    for (uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (uint32_t *dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    initialise_monitor_handles();
    __libc_init_array();
    exit(main());
}

static void fault_handler(void) {
    printf("mcu: fault\n");
    exit(3);
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(&_estack), reset_handler, fault_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, 0, 0, 0, 0, fault_handler, fault_handler, 0, fault_handler,
    fault_handler,
};

/* The stack pointer where the flight calls the clock, right beside each update call; the
 * first call of a flight (after init) paints the stack below it, so the deepest use found
 * afterwards is the updates' (and the shallower plant's), not init's. */
static uintptr_t call_sp = UINTPTR_MAX;
static int painted;
static void paint_stack_below(uintptr_t sp);

/* SysTick counts down from 2^24 - 1 on the processor clock. */
uint32_t flight_clock(void) {
    uintptr_t sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    if (sp < call_sp) call_sp = sp;
    if (!painted) {
        paint_stack_below(sp);
        painted = 1;
    }
    return SYST_CVR;
}
uint32_t flight_clock_elapsed(uint32_t start, uint32_t end) { return (start - end) & 0xFFFFFFu; }

/* 2 * n + const instructions: subs + bne per turn. */
__attribute__((noinline)) static void spin(uint32_t n) {
    __asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n)::"cc");
}

static uint32_t timed_spin(uint32_t n) {
    const uint32_t start = flight_clock();
    spin(n);
    return flight_clock_elapsed(start, flight_clock());
}

/* Deepest stack use since painting: the lowest word no longer holding the paint. */
static void paint_stack_below(uintptr_t sp) {
    for (uint32_t *w = &_sstack; (uintptr_t)w < sp - 64; ++w) *w = STACK_PAINT;
}
static uintptr_t deepest_stack(void) {
    uint32_t *w = &_sstack;
    while (w < &_estack && *w == STACK_PAINT) ++w;
    return (uintptr_t)w;
}

/* Rounded, for printing: newlib's printf of a double allocates (dtoa) from the heap that
 * QEMU's semihosting places after the image, which a larger library can leave empty. */
static unsigned long rounded(double x) { return x > 0.0 ? (unsigned long)(x + 0.5) : 0ul; }

static void report(const char *name, const FlightCost *c, uint32_t overhead, double per_instr) {
    const double scale = 1.0 / per_instr;
    const double mean = ((double)c->total / c->updates - overhead) * scale;
    printf("mcu: %s instructions per update: mean %lu max %lu min %lu (%lu updates)\n", name, rounded(mean),
           rounded((c->max - overhead) * scale), rounded((c->min - overhead) * scale), (unsigned long)c->updates);
    static const char *const phases[3] = {"accelerate", "brake", "hold"};
    for (int i = 0; i < 3; ++i)
        if (c->phase_updates[i] > 0)
            printf("mcu: %s   %-10s mean %lu max %lu (%lu updates)\n", name, phases[i],
                   rounded(((double)c->phase_total[i] / c->phase_updates[i] - overhead) * scale),
                   rounded((c->phase_max[i] - overhead) * scale), (unsigned long)c->phase_updates[i]);
}

int main(void) {
#ifdef MCU_PROFILE_FLIGHT
    /* scripts/mcu_profile.sh: one flight alone (0 compensated, 1 adaptive), for QEMU's log
     * of executed blocks. */
    FlightResult profiled;
    FlightCost profiled_cost;
    flight_run(MCU_PROFILE_FLIGHT, &profiled, &profiled_cost);
    return profiled.status != 0;
#endif
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
    /* Clock units per instruction, and the cost of reading the clock itself. */
    const uint32_t start = flight_clock();
    const uint32_t overhead = flight_clock_elapsed(start, flight_clock());
    const double per_instr = (double)(timed_spin(100001) - timed_spin(1)) / 200000.0;

    FlightResult r[2];
    FlightCost c[2];
    uint32_t stack[2];
    for (int i = 0; i < 2; ++i) {
        painted = 0;
        flight_run(i, &r[i], &c[i]);
        /* Below the caller's frame: the update and all it calls (the plant is shallower). */
        stack[i] = (uint32_t)(call_sp - deepest_stack());
    }

    /* The race: a look-ahead and an update per tick (the stack of either, the deeper). */
    FlightResult race;
    FlightCost race_cost, race_update;
    painted = 0;
    call_sp = UINTPTR_MAX;
    flight_race(&race, &race_cost, &race_update);
    const uint32_t race_stack = (uint32_t)(call_sp - deepest_stack());

    flight_print("compensated", &r[0]);
    flight_print("adaptive", &r[1]);
    flight_print("racing", &race);
    printf("mcu: clock units per instruction %lu/10000, empty measurement %lu units\n", rounded(per_instr * 1e4),
           (unsigned long)overhead);
    report("compensated", &c[0], overhead, per_instr);
    report("adaptive", &c[1], overhead, per_instr);
    /* A racing tick's count includes the clock read between its two calls (~14 instructions). */
    report("racing tick (look-ahead + update)", &race_cost, overhead, per_instr);
    report("racing update alone", &race_update, overhead, per_instr);
    printf("mcu: racing: %lu gates passed in %lu ticks\n", rounded(race.final_distance),
           (unsigned long)race_cost.updates);
    printf("mcu: stack used by one update %lu bytes compensated, %lu adaptive (deepest, below the caller's frame)\n",
           (unsigned long)stack[0], (unsigned long)stack[1]);
    printf("mcu: stack used by one racing tick %lu bytes\n", (unsigned long)race_stack);
    return r[0].status != 0 || r[1].status != 0 || race.status != 0;
}
