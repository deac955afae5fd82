/*
 * TransBoat board firmware for the Arduino Mega 2560 (ATmega2560, 16 MHz), avr-libc only.
 *
 * Outputs: 50 Hz PWM from the 16-bit timers in fast PWM mode 14 (TOP = ICRn = 39999,
 * prescaler 8: 0.5 us per count), so pulse widths are exact to the count and glitch-free
 * (OCRn is double-buffered and updated at BOTTOM):
 *   thrusters 1-3  OC1A PB5 (D11), OC1B PB6 (D12), OC1C PB7 (D13)
 *   thruster 4     OC3A PE3 (D5)
 *   servos 1-2     OC3B PE4 (D2),  OC3C PE5 (D3)
 *   servos 3-4     OC4A PH3 (D6),  OC4B PH4 (D7)
 * Protocol: docs/hardware-protocol.md (COBS, CRC-16/CCITT-FALSE, little-endian), on USART0
 * at 115200 baud. Safety: boots disarmed with thrusters at 1500 us and servos at 1000 us
 * (0 deg); thrust clamped to THRUST_MIN_US..THRUST_MAX_US; 250 ms without a valid frame while
 * armed -> thrusters neutral, disarmed, FAILSAFE flag (servos hold); the AVR watchdog (120 ms)
 * resets a hung loop, and the board boots disarmed again (WDT_RESET flag). At start the
 * board announces itself with one unsolicited TELEMETRY (ack_seq 0): after the DTR reset of
 * opening the port, the host waits for it instead of sleeping through the bootloader.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <string.h>

#define NEUTRAL_US 1500u
#define THRUST_MIN_US 1100u
#define THRUST_MAX_US 1900u
#define SERVO_MAX_CDEG 18000u
#define LINK_WATCHDOG_MS 250u
#define MAX_ENCODED 33u
/* supply divider: 5 V full scale of ADC0 behind a 47k/10k divider = 5.7 x */
#define SUPPLY_NUM 57u
#define SUPPLY_DEN 10u

enum { T_THRUST = 0x01, T_SERVO = 0x02, T_ARM = 0x03, T_DISARM = 0x04, T_HEARTBEAT = 0x05,
       T_TELEMETRY = 0x81 };
enum { F_ARMED = 0x01, F_FAILSAFE = 0x02, F_REJECTED = 0x04, F_CLAMPED = 0x08,
       F_WDT_RESET = 0x10 };

static volatile uint32_t g_ms;
static volatile uint8_t rx_buf[128];
static volatile uint8_t rx_head, rx_tail;

static uint16_t thrust_us[4] = {NEUTRAL_US, NEUTRAL_US, NEUTRAL_US, NEUTRAL_US};
static uint16_t servo_cdeg[4];
static uint8_t armed, failsafe, wdt_flag;
static uint16_t rx_errors;
static uint32_t last_valid_ms;
uint8_t mcusr_mirror __attribute__((section(".noinit")));

/* The watchdog stays enabled across its own reset: switch it off before main. */
void early_wdt_off(void) __attribute__((naked, used, section(".init3")));
void early_wdt_off(void) {
    mcusr_mirror = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

ISR(TIMER0_COMPA_vect) { g_ms++; }

ISR(USART0_RX_vect) {
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1) & 127);
    if (next != rx_tail) {
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

static uint32_t millis(void) {
    uint32_t m;
    uint8_t s = SREG;
    cli();
    m = g_ms;
    SREG = s;
    return m;
}

static uint16_t crc16(const uint8_t *d, uint8_t n) {
    uint16_t c = 0xFFFF;
    while (n--) {
        c ^= (uint16_t)(*d++) << 8;
        for (uint8_t i = 0; i < 8; i++) c = (c & 0x8000) ? (uint16_t)((c << 1) ^ 0x1021) : (uint16_t)(c << 1);
    }
    return c;
}

static void uart_put(uint8_t b) {
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = b;
}

/* ------------------------------------------------------------------ outputs */
static void apply_outputs(void) {
    OCR1A = thrust_us[0] * 2u - 1u; /* fast PWM: high for OCR + 1 counts */
    OCR1B = thrust_us[1] * 2u - 1u;
    OCR1C = thrust_us[2] * 2u - 1u;
    OCR3A = thrust_us[3] * 2u - 1u;
    /* servo: 1000 us at 0 deg .. 2000 us at 180 deg */
    uint16_t s[4];
    for (uint8_t i = 0; i < 4; i++) s[i] = (uint16_t)(1000u + (uint32_t)servo_cdeg[i] * 1000u / 18000u);
    OCR3B = s[0] * 2u - 1u;
    OCR3C = s[1] * 2u - 1u;
    OCR4A = s[2] * 2u - 1u;
    OCR4B = s[3] * 2u - 1u;
}

static void pwm_init(void) {
    apply_outputs();
    /* fast PWM, TOP = ICRn, non-inverting on the channels used, clk/8 */
    ICR1 = 39999;
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(COM1C1) | _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11);
    ICR3 = 39999;
    TCCR3A = _BV(COM3A1) | _BV(COM3B1) | _BV(COM3C1) | _BV(WGM31);
    TCCR3B = _BV(WGM33) | _BV(WGM32) | _BV(CS31);
    ICR4 = 39999;
    TCCR4A = _BV(COM4A1) | _BV(COM4B1) | _BV(WGM41);
    TCCR4B = _BV(WGM43) | _BV(WGM42) | _BV(CS41);
    DDRB |= _BV(PB5) | _BV(PB6) | _BV(PB7);
    DDRE |= _BV(PE3) | _BV(PE4) | _BV(PE5);
    DDRH |= _BV(PH3) | _BV(PH4);
}

static void neutral(void) {
    for (uint8_t i = 0; i < 4; i++) thrust_us[i] = NEUTRAL_US;
    apply_outputs();
}

static uint16_t supply_mv(void) {
    ADCSRA |= _BV(ADSC);
    uint16_t guard = 0;
    while ((ADCSRA & _BV(ADSC)) && ++guard < 2000) {
    }
    uint32_t mv = (uint32_t)ADC * 5000u / 1023u * SUPPLY_NUM / SUPPLY_DEN;
    return mv > 65535u ? 65535u : (uint16_t)mv;
}

/* ------------------------------------------------------------------ protocol */
static void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }

static void send_frame(const uint8_t *raw, uint8_t n) {
    /* COBS encode on the fly: find each run up to the next zero */
    uint8_t i = 0;
    while (i <= n) {
        uint8_t j = i;
        while (j < n && raw[j] != 0 && j - i < 254) j++;
        uart_put((uint8_t)(j - i + 1));
        for (uint8_t k = i; k < j; k++) uart_put(raw[k]);
        i = (uint8_t)(j + 1);
    }
    uart_put(0);
}

static void telemetry(uint16_t seq, uint8_t flags, uint16_t since_ms) {
    uint8_t raw[30];
    raw[0] = T_TELEMETRY;
    put16(raw + 1, seq);
    put16(raw + 3, seq);
    raw[5] = flags | (armed ? F_ARMED : 0) | (failsafe ? F_FAILSAFE : 0) | wdt_flag;
    for (uint8_t i = 0; i < 4; i++) put16(raw + 6 + 2 * i, thrust_us[i]);
    for (uint8_t i = 0; i < 4; i++) put16(raw + 14 + 2 * i, servo_cdeg[i]);
    put16(raw + 22, since_ms);
    put16(raw + 24, supply_mv());
    put16(raw + 26, rx_errors);
    put16(raw + 28, crc16(raw, 28));
    send_frame(raw, 30);
}

static void handle(const uint8_t *raw, uint8_t n) {
    uint8_t type = raw[0];
    uint16_t seq = get16(raw + 1);
    const uint8_t *body = raw + 3;
    uint8_t len = (uint8_t)(n - 5);
    uint8_t want = (type == T_THRUST || type == T_SERVO) ? 8 : 0;
    if (!(type >= T_THRUST && type <= T_HEARTBEAT) || len != want) {
        rx_errors++;
        return;
    }
    uint32_t now = millis();
    uint32_t since = now - last_valid_ms;
    last_valid_ms = now;
    uint8_t flags = 0;
    if (type == T_ARM) {
        armed = 1;
        failsafe = 0;
    } else if (type == T_DISARM) {
        armed = 0;
        neutral();
    } else if (type == T_THRUST) {
        uint16_t v[4];
        uint8_t any = 0;
        for (uint8_t i = 0; i < 4; i++) {
            uint16_t p = get16(body + 2 * i);
            if (p != NEUTRAL_US) any = 1;
            uint16_t c = p < THRUST_MIN_US ? THRUST_MIN_US : (p > THRUST_MAX_US ? THRUST_MAX_US : p);
            if (c != p) flags |= F_CLAMPED;
            v[i] = c;
        }
        if (armed) {
            memcpy(thrust_us, v, sizeof v);
            apply_outputs();
        } else if (any) {
            flags |= F_REJECTED;
        }
    } else if (type == T_SERVO) {
        uint16_t v[4];
        for (uint8_t i = 0; i < 4; i++) {
            uint16_t a = get16(body + 2 * i);
            if (a > SERVO_MAX_CDEG) { a = SERVO_MAX_CDEG; flags |= F_CLAMPED; }
            v[i] = a;
        }
        if (armed) {
            memcpy(servo_cdeg, v, sizeof v);
            apply_outputs();
        } else {
            flags |= F_REJECTED;
        }
    }
    telemetry(seq, flags, since > 65535u ? 65535u : (uint16_t)since);
}

/* a COBS frame (without its delimiter) of n bytes */
static void frame_done(uint8_t *enc, uint8_t n) {
    uint8_t raw[MAX_ENCODED];
    uint8_t m = 0, i = 0;
    while (i < n) {
        uint8_t code = enc[i];
        if (code == 0 || i + code > n) { rx_errors++; return; }
        for (uint8_t k = (uint8_t)(i + 1); k < i + code; k++) raw[m++] = enc[k];
        i = (uint8_t)(i + code);
        if (code != 0xFF && i < n) raw[m++] = 0;
    }
    if (m < 5 || crc16(raw, (uint8_t)(m - 2)) != get16(raw + m - 2)) { rx_errors++; return; }
    handle(raw, m);
}

int main(void) {
    if (mcusr_mirror & _BV(WDRF)) wdt_flag = F_WDT_RESET;
    pwm_init();
    /* 1 ms tick: timer0 CTC, clk/64, 250 counts */
    TCCR0A = _BV(WGM01);
    TCCR0B = _BV(CS01) | _BV(CS00);
    OCR0A = 249;
    TIMSK0 = _BV(OCIE0A);
    /* USART0 115200 8N1, double speed */
    UCSR0A = _BV(U2X0);
    UBRR0 = 16;
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    /* ADC0, AVcc reference, clk/128 */
    ADMUX = _BV(REFS0);
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
    wdt_enable(WDTO_120MS);
    sei();
    telemetry(0, 0, 0); /* boot announcement: disarmed, neutral */

    uint8_t enc[MAX_ENCODED];
    uint8_t n = 0, overflow = 0;
    for (;;) {
        wdt_reset();
        while (rx_tail != rx_head) {
            uint8_t b = rx_buf[rx_tail];
            rx_tail = (uint8_t)((rx_tail + 1) & 127);
            if (b != 0) {
                if (n < MAX_ENCODED) enc[n++] = b; else overflow = 1;
                continue;
            }
            if (overflow) rx_errors++;
            else if (n) frame_done(enc, n);
            n = 0;
            overflow = 0;
        }
        if (armed && millis() - last_valid_ms > LINK_WATCHDOG_MS) {
            armed = 0;
            failsafe = 1;
            neutral();
        }
    }
}
