# Firmware of the walkertrack motor board (ATmega328P, 16 MHz), its host unit
# tests and the simavr harness. Targets:
#   make firmware   build/walkertrack.elf and .hex (avr-gcc, avr-libc)
#   make size       flash and RAM use of the image
#   make test       host unit tests of the portable code (cc)
#   make harness    build/harness, the simulated board (libsimavr)
#   make all        all of them
MCU     := atmega328p
F_CPU   := 16000000UL
BUILD   := build
WARN    := -Wall -Wextra -Werror
PORTABLE := src/protocol.c src/pid.c src/control.c

AVR_CC     := avr-gcc
AVR_CFLAGS := -std=gnu99 -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -ffunction-sections -fdata-sections $(WARN)
AVR_LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections

HOST_CC     ?= cc
HOST_CFLAGS := -std=c99 -O2 -g $(WARN)

.PHONY: all firmware size test harness clean
all: firmware size test harness

firmware: $(BUILD)/walkertrack.hex

$(BUILD):
	mkdir -p $@

$(BUILD)/walkertrack.elf: src/main.c $(PORTABLE) src/*.h | $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) $(AVR_LDFLAGS) -o $@ src/main.c $(PORTABLE)

$(BUILD)/walkertrack.hex: $(BUILD)/walkertrack.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# Flash = .text + .data (initial values live in flash); RAM = .data + .bss.
size: $(BUILD)/walkertrack.elf
	@avr-size -A $< | awk -v mcu=$(MCU) \
	  '$$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} \
	   END{printf "%s: flash %d of 32768 bytes (%.1f%%), RAM %d of 2048 bytes (%.1f%%, stack not counted)\n", \
	       mcu, t+d, 100*(t+d)/32768, d+b, 100*(d+b)/2048}'

$(BUILD)/test_host: test/test_host.c $(PORTABLE) src/*.h | $(BUILD)
	$(HOST_CC) $(HOST_CFLAGS) -o $@ test/test_host.c $(PORTABLE) -lm

test: $(BUILD)/test_host
	$(BUILD)/test_host test/vectors.txt

$(BUILD)/harness: sim/harness.c | $(BUILD)
	$(HOST_CC) $(HOST_CFLAGS) -I/usr/include/simavr -o $@ sim/harness.c -lsimavr -lm

harness: $(BUILD)/harness

clean:
	rm -rf $(BUILD)
