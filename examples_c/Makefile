# Host C checks of libconsim. `make check` builds libconsim (release), then every program in
# PROGRAMS four ways and runs it: plain C99, as C++, under ASan+UBSan, and under valgrind.
# Each program checks values itself and exits non-zero on failure.
#
# Link line for C users: libconsim.a needs no native library of its own (`cargo rustc --release
# -p consim-ffi -- --print native-static-libs` prints none; scripts/check-packaging.sh checks);
# the programs here use the C math library themselves:
#   cc -std=c99 -I include app.c target/release/libconsim.a -lm
ROOT     := $(abspath ..)
BUILD    := build
LIB      := $(ROOT)/target/release/libconsim.a
LIBDIR   := $(ROOT)/target/release
INC      := -I$(ROOT)/include
NATIVE   := -lm
# The shared library's SONAME is libconsim.so.<ABI>: the .shared programs find it through a
# symlink of that name in $(BUILD)/lib (their rpath) to cargo's libconsim.so.
ABI      := $(shell sed -n 's/^\#define CONSIM_ABI_VERSION \([0-9]*\)$$/\1/p' $(ROOT)/include/consim.h)
SONAME   := $(BUILD)/lib/libconsim.so.$(ABI)
WARN     := -Wall -Wextra -Werror -pedantic
CFLAGS   ?= -O2 -g
CC       ?= cc
CXX      ?= c++

# One program per line; each is <name>.c in this folder. Modules add theirs here.
PROGRAMS := abi_check bits segments active_loop bnn scenarios synthesize consim_demo segment_query corrupt road learner imitation policy queries reward_policy learner_model synthesize_choice

.PHONY: all lib check run-plain run-cxx run-asan run-valgrind run-shared clean
all: lib $(addprefix $(BUILD)/,$(PROGRAMS))

lib:
	cd $(ROOT) && cargo build --release -q -p consim-ffi

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/%: %.c check.h $(ROOT)/include/consim.h $(LIB) | $(BUILD)
	$(CC) -std=c99 $(WARN) $(CFLAGS) $(INC) $< $(LIB) $(NATIVE) -o $@

$(BUILD)/%.cxx: %.c check.h $(ROOT)/include/consim.h $(LIB) | $(BUILD)
	$(CXX) -x c++ -std=c++11 $(WARN) $(CFLAGS) $(INC) $< -x none $(LIB) $(NATIVE) -o $@

$(BUILD)/%.asan: %.c check.h $(ROOT)/include/consim.h $(LIB) | $(BUILD)
	$(CC) -std=c11 $(WARN) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all \
	  -fno-omit-frame-pointer $(INC) $< $(LIB) $(NATIVE) -o $@

$(SONAME): $(LIB) | $(BUILD)
	mkdir -p $(BUILD)/lib && ln -sf $(LIBDIR)/libconsim.so $@

$(BUILD)/%.shared: %.c check.h $(ROOT)/include/consim.h $(LIB) $(SONAME) | $(BUILD)
	$(CC) -std=c99 $(WARN) $(CFLAGS) $(INC) $< -L$(LIBDIR) -Wl,-rpath,$(abspath $(BUILD)/lib) \
	  -lconsim -lm -o $@

# Runs one kind of build of every program; counts passes and failures.
define run_all
	@pass=0; fail=0; for p in $(PROGRAMS); do \
	  if $(2) $(BUILD)/$$p$(1) > $(BUILD)/$$p$(1).log 2>&1; then pass=$$((pass+1)); \
	  else fail=$$((fail+1)); echo "FAIL: $(2) $$p$(1) (log: examples_c/$(BUILD)/$$p$(1).log)"; tail -20 $(BUILD)/$$p$(1).log; fi; \
	done; echo "c-checks $(3): $$pass passed, $$fail failed"; test $$fail -eq 0
endef

VALGRIND := valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=all -q

check: lib
	@$(MAKE) -s --no-print-directory $(addprefix $(BUILD)/,$(PROGRAMS)) \
	  $(addsuffix .cxx,$(addprefix $(BUILD)/,$(PROGRAMS))) \
	  $(addsuffix .asan,$(addprefix $(BUILD)/,$(PROGRAMS))) \
	  $(addsuffix .shared,$(addprefix $(BUILD)/,$(PROGRAMS)))
	$(call run_all,,,c99)
	$(call run_all,.cxx,,c++)
	$(call run_all,.asan,env ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1,asan+ubsan)
	$(call run_all,.shared,,shared-lib)
	@if command -v valgrind >/dev/null; then :; else echo "valgrind missing: run scripts/setup.sh"; exit 1; fi
	$(call run_all,,$(VALGRIND),valgrind)

clean:
	rm -rf $(BUILD)
