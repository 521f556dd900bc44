# Builds app.c against an installed libconsim found by pkg-config (scripts/install.sh), linked
# statically (app-static) and dynamically (app-shared), and runs both:
#   make -C examples_c/pkgconfig check PKG_CONFIG_PATH=<prefix>/lib/pkgconfig
# Static: the archive named by consim.pc's `staticlib` variable, then the native libraries of
# `pkg-config --static` (Libs.private). Shared: `pkg-config --libs consim`; the program finds
# libconsim.so.<ABI> through LD_LIBRARY_PATH=<libdir> (or an rpath, as you prefer).
PKG_CONFIG ?= pkg-config
CC         ?= cc
CFLAGS     ?= -O2
WARN       := -std=c99 -Wall -Wextra -Werror -pedantic -Wconversion
BUILD      ?= build

CONSIM_CFLAGS := $(shell $(PKG_CONFIG) --cflags consim)
CONSIM_LIBDIR := $(shell $(PKG_CONFIG) --variable=libdir consim)
CONSIM_STATIC := $(shell $(PKG_CONFIG) --variable=staticlib consim) \
                 $(filter-out -L% -lconsim,$(shell $(PKG_CONFIG) --static --libs consim))
CONSIM_SHARED := $(shell $(PKG_CONFIG) --libs consim)

.PHONY: all check clean
all: $(BUILD)/app-static $(BUILD)/app-shared

$(BUILD):
	mkdir -p $@

$(BUILD)/app-static: app.c | $(BUILD)
	$(CC) $(WARN) $(CFLAGS) $(CONSIM_CFLAGS) $< $(CONSIM_STATIC) -o $@

$(BUILD)/app-shared: app.c | $(BUILD)
	$(CC) $(WARN) $(CFLAGS) $(CONSIM_CFLAGS) $< $(CONSIM_SHARED) -o $@

check: all
	$(BUILD)/app-static
	LD_LIBRARY_PATH=$(CONSIM_LIBDIR) $(BUILD)/app-shared

clean:
	rm -rf $(BUILD)
