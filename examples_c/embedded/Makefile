# SPDX-License-Identifier: MIT
# Firmware builds of ../bits.c against the Rust static library, and the same program for the
# host. Driven by scripts/firmware.sh, which builds the libraries first:
#   cargo build --release -p consim-ffi --target thumbv7em-none-eabihf --features panic-never
#   cargo build --release -p consim-ffi --target thumbv7m-none-eabi    --features panic-never
#   cargo build --release -p consim-ffi
# Targets: m4f (build/bits-m4f.elf), m3 (build/bits-m3.elf), host (build/bits-host), all;
# cost (build/cost-m4f.elf: cost.c, the embedded BNN's footprint and one-step prediction,
# counted by scripts/mcu-cost.sh); cost-posterior (build/cost-posterior-m4f.elf: posterior
# updates at d = 5, M = 512, counted by scripts/mcu-cost-posterior.sh); stack-m4f, stack-m3
# (build/stack-*.elf: stack.c, the painted-stack high-water of every group of entry points,
# checked against budget.txt); datasheet-m4f, datasheet-m3 (build/datasheet-*-m*.elf:
# datasheet.c at M = 128 and 512 on the M4F and the M3: instructions and stack of
# the learner's real-time calls, checked against budget.txt).

ROOT       ?= ../..
INC        ?= $(ROOT)/include
TARGET_DIR ?= $(ROOT)/target
OUT        ?= build

M4F_LIB  ?= $(TARGET_DIR)/thumbv7em-none-eabihf/release/libconsim.a
M3_LIB   := $(TARGET_DIR)/thumbv7m-none-eabi/release/libconsim.a
HOST_LIB := $(TARGET_DIR)/release/libconsim.a

ARM_CC  ?= arm-none-eabi-gcc
READELF ?= arm-none-eabi-readelf
HOST_CC ?= cc

# The float ABI must match the Rust target exactly (research pitfall P5).
M4F_ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
M3_ARCH  := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft

# -ffp-contract=off: the C side must never fuse a*b+c (the M4F has VFMA); bits.c only does
# exact arithmetic anyway.
WARN     := -std=c99 -Wall -Wextra -Werror -pedantic
FW_CFLAGS := $(WARN) -O2 -g -ffunction-sections -fdata-sections -ffp-contract=off \
             -I$(INC) -DBITS_STACK_PROBE
FW_LDFLAGS := --specs=nano.specs --specs=rdimon.specs -nostartfiles -Wl,--gc-sections \
              -Wl,--no-warn-execstack

# Every exported consim_* function is made a GC root, so the panic-never link proves the
# whole C API (not only what bits.c calls) free of panic paths. readelf, not nm: the archive
# members carry LLVM bitcode that binutils' nm plugin cannot read (it then lists nothing).
exports = $(shell $(READELF) -sW $(1) 2>/dev/null | \
            awk '$$5 == "GLOBAL" && $$7 != "UND" && $$8 ~ /^consim_/ { print $$8 }' | sort -u)
roots = $(foreach s,$(call exports,$(1)),-Wl,--require-defined=$(s))

# Host link line: libconsim.a needs no native library (`--print native-static-libs` of
# consim-ffi prints none); bits.c itself uses the C math library.
HOST_LIBS := -lm

.PHONY: all m4f m3 host cost cost-posterior stack-m4f stack-m3 datasheet-m4f datasheet-m3 clean
all: m4f m3 host
m4f: $(OUT)/bits-m4f.elf
m3: $(OUT)/bits-m3.elf
host: $(OUT)/bits-host

$(OUT):
	mkdir -p $@

$(OUT)/bits-m4f.elf: ../bits.c startup.c mps2_an386.ld $(M4F_LIB) | $(OUT)
	$(ARM_CC) $(M4F_ARCH) $(FW_CFLAGS) $(FW_LDFLAGS) -T mps2_an386.ld \
	  -Wl,-Map=$(OUT)/bits-m4f.map $(call roots,$(M4F_LIB)) \
	  startup.c ../bits.c $(M4F_LIB) -o $@

# The M3 board's 256 KiB of flash no longer holds every export of the soft-float build, so
# the no-panic proof (all exports as GC roots) links a second image with the same script but
# 1 MiB of flash, which is never run; the image run under QEMU keeps what bits.c calls.
$(OUT)/bits-m3.elf: ../bits.c startup.c lm3s6965.ld $(M3_LIB) | $(OUT)
	sed 's/LENGTH = 256K/LENGTH = 1024K/' lm3s6965.ld > $(OUT)/proof-m3.ld
	$(ARM_CC) $(M3_ARCH) $(FW_CFLAGS) -DSTACK_PAINT_BYTES=12288u $(FW_LDFLAGS) -T $(OUT)/proof-m3.ld \
	  $(call roots,$(M3_LIB)) startup.c ../bits.c $(M3_LIB) -o $(OUT)/proof-m3.elf
	$(ARM_CC) $(M3_ARCH) $(FW_CFLAGS) -DSTACK_PAINT_BYTES=12288u $(FW_LDFLAGS) -T lm3s6965.ld \
	  -Wl,-Map=$(OUT)/bits-m3.map startup.c ../bits.c $(M3_LIB) -o $@

cost: $(OUT)/cost-m4f.elf
stack-m4f: $(OUT)/stack-m4f.elf
stack-m3: $(OUT)/stack-m3.elf

$(OUT)/stack-m4f.elf: stack.c startup.c mps2_an386.ld $(M4F_LIB) | $(OUT)
	$(ARM_CC) $(M4F_ARCH) $(FW_CFLAGS) -DSTACK_PAINT_BYTES=65536u $(FW_LDFLAGS) -T mps2_an386.ld \
	  startup.c stack.c $(M4F_LIB) -o $@

# The M3 stack probe runs on QEMU's mps2-an385 (Cortex-M3, the an386's 4 MiB memory map): a
# firmware that links every group of entry points outgrew the lm3s6965's 256 KiB of flash.
$(OUT)/stack-m3.elf: stack.c startup.c mps2_an386.ld $(M3_LIB) | $(OUT)
	$(ARM_CC) $(M3_ARCH) $(FW_CFLAGS) -DSTACK_PAINT_BYTES=24576u $(FW_LDFLAGS) -T mps2_an386.ld \
	  startup.c stack.c $(M3_LIB) -o $@

datasheet-m4f: $(OUT)/datasheet-m4f-m128.elf $(OUT)/datasheet-m4f-m512.elf
datasheet-m3: $(OUT)/datasheet-m3-m128.elf $(OUT)/datasheet-m3-m512.elf

$(OUT)/datasheet-m4f-m%.elf: datasheet.c startup.c mps2_an386.ld $(M4F_LIB) | $(OUT)
	$(ARM_CC) $(M4F_ARCH) $(FW_CFLAGS) -DDS_SAMPLES=$*u -DSTACK_PAINT_BYTES=32768u $(FW_LDFLAGS) \
	  -T mps2_an386.ld startup.c datasheet.c $(M4F_LIB) -o $@

# The M3 data sheet runs on QEMU's mps2-an385 (Cortex-M3, the same 4 MiB memory map as the
# an386): the lm3s6965's 64 KiB of RAM do not hold a learner at M = 128 with 148-step pairs.
$(OUT)/datasheet-m3-m%.elf: datasheet.c startup.c mps2_an386.ld $(M3_LIB) | $(OUT)
	$(ARM_CC) $(M3_ARCH) $(FW_CFLAGS) -DDS_SAMPLES=$*u -DSTACK_PAINT_BYTES=32768u $(FW_LDFLAGS) \
	  -T mps2_an386.ld startup.c datasheet.c $(M3_LIB) -o $@

$(OUT)/cost-m4f.elf: cost.c startup.c mps2_an386.ld $(M4F_LIB) | $(OUT)
	$(ARM_CC) $(M4F_ARCH) $(WARN) -O2 -g -ffunction-sections -fdata-sections -ffp-contract=off \
	  -I$(INC) $(FW_LDFLAGS) -T mps2_an386.ld startup.c cost.c $(M4F_LIB) -o $@

cost-posterior: $(OUT)/cost-posterior-m4f.elf

$(OUT)/cost-posterior-m4f.elf: cost_posterior.c startup.c mps2_an386.ld $(M4F_LIB) | $(OUT)
	$(ARM_CC) $(M4F_ARCH) $(WARN) -O2 -g -ffunction-sections -fdata-sections -ffp-contract=off \
	  -I$(INC) $(FW_LDFLAGS) -T mps2_an386.ld startup.c cost_posterior.c $(M4F_LIB) -o $@

$(OUT)/bits-host: ../bits.c $(HOST_LIB) | $(OUT)
	$(HOST_CC) $(WARN) -O2 -g -ffp-contract=off -I$(INC) ../bits.c $(HOST_LIB) $(HOST_LIBS) -o $@

clean:
	rm -rf $(OUT)
