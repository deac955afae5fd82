# Firmware for the Arduino Mega 2560 (avr-gcc, avr-libc) and its simavr harness.
#   make            -> $(BUILD)/transboat.elf, .hex
#   make harness    -> $(BUILD)/fil (the simavr harness, links libsimavr)
#   make flash PORT=/dev/ttyACM0   (avrdude, stk500v2 bootloader of the Mega)
BUILD ?= build
MCU = atmega2560
F_CPU = 16000000UL
CC = avr-gcc
CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu99 -Wall -Wextra -Werror
HOSTCC ?= gcc
SIMAVR_CFLAGS ?= -I/usr/include/simavr
SIMAVR_LIBS ?= -lsimavr -lutil -lpthread

all: $(BUILD)/transboat.hex

$(BUILD)/transboat.elf: transboat.c | $(BUILD)
	$(CC) $(CFLAGS) -o $@ $<

$(BUILD)/transboat.hex: $(BUILD)/transboat.elf
	avr-objcopy -O ihex -R .eeprom $< $@

harness: $(BUILD)/fil

$(BUILD)/fil: harness/fil.c | $(BUILD)
	$(HOSTCC) -O2 -Wall -o $@ $< $(SIMAVR_CFLAGS) $(SIMAVR_LIBS)

$(BUILD):
	mkdir -p $@

flash: $(BUILD)/transboat.hex
	avrdude -p m2560 -c wiring -P $(PORT) -b 115200 -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)

.PHONY: all harness flash clean
