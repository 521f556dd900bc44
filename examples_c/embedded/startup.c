/* SPDX-License-Identifier: MIT */
/*
 * Minimal Cortex-M startup for the libconsim test firmware (QEMU mps2-an386 = Cortex-M4F,
 * and lm3s6965evb = Cortex-M3), with newlib + rdimon semihosting for stdio and exit.
 *
 * - Vector table: initial SP, Reset_Handler, and fault handlers that report over semihosting
 *   and make QEMU exit with status 1 (never a silent `for(;;)` hang; research pitfall P9).
 * - Reset_Handler: copies .data, zeroes .bss, enables the FPU when the build uses it (CPACR
 *   CP10/CP11 full access; pitfall P5: the first float instruction would fault otherwise),
 *   then initialise_monitor_handles(), __libc_init_array() and exit(main()). FPSCR keeps its
 *   reset value (round to nearest, no flush-to-zero): bit-identity with the host needs that.
 * - bits_stack_paint / bits_stack_used: the stack high-water probe used by ../bits.c when it
 *   is built with -DBITS_STACK_PROBE.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

/* Linker-script symbols (mps2_an386.ld, lm3s6965.ld). */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack, _stack_floor;

extern int main(void);
extern void initialise_monitor_handles(void);
extern void __libc_init_array(void);

void Reset_Handler(void);
void Fault_Handler(void);

/* -nostartfiles drops crti/crtn, but __libc_init_array still calls _init. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

/* ARM semihosting call (BKPT 0xAB in Thumb state); QEMU serves it in any processor mode. */
static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

#define SYS_WRITE0 0x04u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_RUNTIME_ERROR 0x20023u

/* Any fault or unexpected interrupt: say so and stop QEMU with a failure status. */
void Fault_Handler(void)
{
    (void)semihost(SYS_WRITE0, "firmware: FAULT (unexpected exception), exiting with failure\n");
    (void)semihost(SYS_EXIT, (const void *)(uintptr_t)ADP_STOPPED_RUNTIME_ERROR);
    for (;;) {
    }
}

/* 16 core exception vectors; this firmware enables no peripheral interrupt. */
__attribute__((section(".isr_vector"), used)) static void (*const g_vectors[16])(void) = {
    (void (*)(void))(uintptr_t)&_estack, /* initial stack pointer */
    Reset_Handler,
    Fault_Handler, /* NMI */
    Fault_Handler, /* HardFault */
    Fault_Handler, /* MemManage */
    Fault_Handler, /* BusFault */
    Fault_Handler, /* UsageFault */
    0,
    0,
    0,
    0,
    Fault_Handler, /* SVCall */
    Fault_Handler, /* DebugMonitor */
    0,
    Fault_Handler, /* PendSV */
    Fault_Handler, /* SysTick */
};

void Reset_Handler(void)
{
    uint32_t *src = &_sidata;
    uint32_t *dst;
    for (dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
#if defined(__ARM_FP)
    /* CPACR (0xE000ED88): CP10 and CP11 full access, then let it take effect. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    initialise_monitor_handles();
    __libc_init_array();
    exit(main());
}

/* ---- stack high-water probe ---------------------------------------------------------- */

#ifndef STACK_PAINT_BYTES
#define STACK_PAINT_BYTES 16384u
#endif
#define STACK_PATTERN 0xC5C5A5A5u

static uint32_t *g_paint_lo;
static uint32_t *g_paint_hi;

/* Fills the STACK_PAINT_BYTES below the current stack pointer (never below the heap end)
 * with a pattern. Everything below SP is dead: no interrupt is enabled. */
void bits_stack_paint(void)
{
    uint32_t *sp;
    uint32_t *p;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    g_paint_hi = sp;
    g_paint_lo = sp - STACK_PAINT_BYTES / 4u;
    if (g_paint_lo < &_stack_floor) {
        g_paint_lo = &_stack_floor;
    }
    for (p = g_paint_lo; p < g_paint_hi; p++) {
        *(volatile uint32_t *)p = STACK_PATTERN;
    }
}

/* Bytes of stack below the painting SP written since bits_stack_paint (the deepest word that
 * lost its pattern). If the whole region is dirty the true figure may be larger; say so. */
unsigned long bits_stack_used(void)
{
    const uint32_t *p;
    for (p = g_paint_lo; p < g_paint_hi; p++) {
        if (*(volatile const uint32_t *)p != STACK_PATTERN) {
            break;
        }
    }
    if (p == g_paint_lo) {
        fprintf(stderr, "firmware: stack probe region (%lu bytes) exhausted\n",
                (unsigned long)((g_paint_hi - g_paint_lo) * 4));
    }
    return (unsigned long)((const unsigned char *)g_paint_hi - (const unsigned char *)p);
}

/* ---- instruction counter --------------------------------------------------------------
 * Under QEMU with -icount shift=0 the virtual clock advances 1 ns per executed instruction,
 * and SysTick (processor clock) ticks at the board's clock rate, so the tick count of a call
 * is proportional to its instruction count. bits_icount_start calibrates the ratio once on a
 * loop of known length (2 instructions per iteration) and starts the 24-bit down-counter;
 * bits_icount_stop returns the instructions since the start, or ULONG_MAX if the counter
 * wrapped (SysTick's COUNTFLAG: more than 2^24 ticks, about 670 M instructions at 40
 * instructions per tick). Resolution: one tick (40 instructions on mps2-an386). On real
 * hardware the figure is cycles scaled by the calibration, not instructions. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define CALIBRATION_LOOPS 100000u

static uint32_t g_calib_ticks;
static uint32_t g_icount_t0;

static void systick_restart(void)
{
    SYST_CSR = 0u;
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u; /* any write clears the counter and COUNTFLAG */
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
    g_icount_t0 = SYST_CVR;
}

void bits_icount_start(void)
{
    if (g_calib_ticks == 0u) {
        uint32_t n = CALIBRATION_LOOPS, t1;
        systick_restart();
        __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
        t1 = SYST_CVR;
        g_calib_ticks = (g_icount_t0 - t1) & 0xFFFFFFu;
        if (g_calib_ticks == 0u) {
            g_calib_ticks = 1u;
        }
    }
    systick_restart();
}

unsigned long bits_icount_stop(void)
{
    uint32_t t1 = SYST_CVR;
    uint64_t ticks;
    if (SYST_CSR & (1u << 16)) {
        return (unsigned long)-1;
    }
    ticks = (g_icount_t0 - t1) & 0xFFFFFFu;
    return (unsigned long)((ticks * (2u * CALIBRATION_LOOPS) + g_calib_ticks / 2u) / g_calib_ticks);
}
