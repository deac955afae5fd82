/*
 * Firmware-in-the-loop harness: runs firmware/transboat.elf on simavr's ATmega2560, bridges
 * USART0 to a pty, and measures the pulses on the eight PWM pins from simavr's port-pin IRQs
 * (cycle timestamps, 16 cycles per us).
 *
 * stdout, one line each (sim time in us):
 *   PTY <path>                      once, when the pty is ready
 *   P <ch> <t_rise_us> <width_ns>   every pulse; ch 0-3 thrusters, 4-7 servos
 *   RX <t_us>                       a byte was delivered to the UART
 * The simulation is paced to wall time (it never runs ahead; if the host CPU is slow it runs
 * behind, and all times here stay in simulated time). Runs until stdin closes or SIGTERM;
 * an 'R' on stdin resets the MCU, as the DTR pulse of opening a Mega's USB port does.
 * Usage: fil transboat.elf [supply_mV_at_ADC0]
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <avr_adc.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>

static avr_t *avr;
static int master = -1;
static volatile int xon = 1;
static volatile sig_atomic_t stop;

struct channel { int ch; avr_cycle_count_t rise; int high; };
static struct channel chans[8];
static const struct { char port; int pin; } pins[8] = {
    {'B', 5}, {'B', 6}, {'B', 7}, {'E', 3}, /* thrusters 1-4 */
    {'E', 4}, {'E', 5}, {'H', 3}, {'H', 4}, /* servos 1-4 */
};

static unsigned long long sim_us(avr_cycle_count_t c) { return c / 16u; }

static void pin_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct channel *c = param;
    if (value && !c->high) {
        c->high = 1;
        c->rise = avr->cycle;
    } else if (!value && c->high) {
        c->high = 0;
        /* width in ns: 62.5 ns per cycle */
        unsigned long long ns = (avr->cycle - c->rise) * 125ull / 2ull;
        printf("P %d %llu %llu\n", c->ch, sim_us(c->rise), ns);
    }
}

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq; (void)param;
    uint8_t b = (uint8_t)value;
    if (master >= 0 && write(master, &b, 1) < 0) { /* host not reading: drop, as a UART would */ }
}
static void uart_xon(struct avr_irq_t *irq, uint32_t v, void *p) { (void)irq; (void)v; (void)p; xon = 1; }
static void uart_xoff(struct avr_irq_t *irq, uint32_t v, void *p) { (void)irq; (void)v; (void)p; xon = 0; }
static void on_term(int s) { (void)s; stop = 1; }

static double wall(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
    if (argc < 2) { fprintf(stderr, "usage: %s firmware.elf [supply_mV_at_ADC0]\n", argv[0]); return 2; }
    uint32_t adc_mv = argc > 2 ? (uint32_t)atoi(argv[2]) : 2807; /* 16.0 V behind the 5.7x divider */
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw)) { fprintf(stderr, "cannot read %s\n", argv[1]); return 1; }
    avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) { fprintf(stderr, "simavr has no atmega2560\n"); return 1; }
    avr_init(avr);
    avr->frequency = 16000000;
    avr->avcc = avr->vcc = avr->aref = 5000; /* mV: the Mega runs at 5 V */
    avr_load_firmware(avr, &fw);

    int slave;
    char name[256];
    if (openpty(&master, &slave, name, NULL, NULL) < 0) { perror("openpty"); return 1; }
    struct termios t;
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);

    uint32_t f = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &f);
    f &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &f);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff, NULL);
    avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    for (int i = 0; i < 8; i++) {
        chans[i].ch = i;
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(pins[i].port), pins[i].pin),
                                pin_hook, &chans[i]);
    }
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), adc_mv);

    setvbuf(stdout, NULL, _IOLBF, 0); /* line-buffered: the test sees pulses as they happen */
    signal(SIGTERM, on_term);
    signal(SIGPIPE, SIG_IGN);
    printf("PTY %s\n", name);
    fflush(stdout);
    fcntl(0, F_SETFL, fcntl(0, F_GETFL) | O_NONBLOCK);

    double w0 = wall();
    avr_cycle_count_t next_io = 0, next_ctl = 0;
    uint8_t pending[256];
    int npend = 0, ipend = 0;
    while (!stop) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) { fprintf(stderr, "avr stopped: %d\n", state); break; }
        if (avr->cycle < next_io) continue;
        next_io = avr->cycle + 1600; /* every 100 us of sim time */
        if (ipend == npend) {
            ipend = 0;
            npend = (int)read(master, pending, sizeof pending);
            if (npend < 0) npend = 0;
        }
        /* one byte per 100 us: about the 115200 baud line's 87 us per byte */
        if (ipend < npend && xon) {
            avr_raise_irq(uart_in, pending[ipend++]);
            printf("RX %llu\n", sim_us(avr->cycle));
        }
        double ahead = avr->cycle / 16e6 - (wall() - w0);
        if (ahead > 0.002) {
            fflush(stdout);
            usleep((useconds_t)(ahead * 1e6));
        }
        if (avr->cycle >= next_ctl) { /* stdin every 10 ms of sim time, however slow the host */
            next_ctl = avr->cycle + 160000;
            char c;
            ssize_t got = read(0, &c, 1);
            if (got == 0) break; /* stdin closed: the test is done */
            if (got == 1 && c == 'R') avr_reset(avr); /* what DTR does when the port opens */
        }
    }
    fflush(stdout);
    return 0;
}
