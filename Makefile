# dbw: drive-by-wire HIL gateway. Plain GNU make; see README.md.
#
#   make            build every library and program into $(BUILD)
#   make deps       install what is missing (apt-get as root), make the venv
#   make test       unit tests, clang build, HIL tests inside hil/vm
#   make bench      benchmarks (not part of the tests)
#   make bench-rt   the real-time benchmark alone (one hil/vm boot)
#   make mutate     mutation testing of the core on the unit tests (not part of the tests)
#   make soak       fault soak: random faults in back-to-back HIL runs (minutes; not a test)
#   make run        exp2 over real SocketCAN with a report (the shipped controller, mpc)
#   make install    PREFIX/DESTDIR/SYSCONFDIR/CAN_IF honoured (make install-hil: HIL programs too)
#   make help       every target in one line each
#   V=1             show every command
#
# Layout: one static library per folder under src/ (and hil/plant); files named
# *_main.c / *_main.cpp are program entry points and stay out of the libraries.

# ---- cross builds (issue 17; README "Cross builds") ----------------------------
# make CROSS=aarch64-linux-gnu-  /  make CROSS=powerpc-linux-gnu-: the
# self-contained parts (libraries common can config control sched, their unit
# tests, dbw-ctl-xcheck) with Debian's cross toolchain into build/cross-<arch>
# (CROSS_BUILD); codec, descriptor table and task table are generated on the
# host (host venv); cmocka, inih and nlopt are built for the target from
# Debian's source packages by tools/cross-deps.sh (no 32-bit PowerPC packages
# in Debian 12); Eigen is header-only. make test-cross: both targets' tests
# under qemu-user (tools/run-tests.sh cross; part of make test).
# make can-vectors: rewrite tests/vectors/can_frames.tsv from the x86-64 build.
BUILD    ?= build
CROSS    ?=
CROSS_TESTS := test_can_codec test_can_e2e test_can_vectors test_status test_cfg \
               test_sched_table $(basename $(notdir $(wildcard tests/test_ctl_*.c)))
ifneq ($(CROSS),)
CROSS_T      := $(patsubst %-,%,$(CROSS))
CROSS_ARCH   := $(firstword $(subst -, ,$(CROSS_T)))
CROSS_HOST   := $(BUILD)
CROSS_BUILD  ?= $(CROSS_HOST)/cross-$(CROSS_ARCH)
CROSS_DEPS   := $(CROSS_BUILD)/deps
override BUILD := $(CROSS_BUILD)
override CC  := $(CROSS)gcc
override CXX := $(CROSS)g++
override VENV := $(CROSS_HOST)/venv
override PKG_CFLAGS := $(shell pkg-config --cflags eigen3) -I$(CROSS_DEPS)/include
override PKG_LIBS   := -L$(CROSS_DEPS)/lib -lnlopt -lcmocka -linih
override LIBDIRS    := src/common src/config src/can src/control src/sched
override LINK_ORDER := sched config control can common
override EXISTING_PROGRAMS :=
override TEST_SRCS  := $(foreach t,$(CROSS_TESTS),$(wildcard tests/$(t).c))
# issue 16's message authentication needs OpenSSL's libcrypto, which Debian has
# no 32-bit PowerPC package of; built from source it costs about 2.5 CPU-min per
# target in every fresh make test. Left out of cross builds until the bus uses
# it (README "Cross builds").
CROSS_LEAVE_OUT := src/can/dbw_can_secoc.c src/can/dbw_can_auth.c
$(CROSS_DEPS)/.complete:
	$(call msg,DEPS,$(CROSS_DEPS))
	$(Q)tools/cross-deps.sh $(CROSS_T) $(CROSS_DEPS) $(CROSS_HOST)/cross-src
$(BUILD)/gen/minibaja.h $(BUILD)/gen/dbw_task_table.h: | $(CROSS_DEPS)/.complete
# qemu-ppc's sysroot: Debian's, with libm's ISA 3.0 mffs forms read as mffs
# (what a pre-POWER9 CPU does; qemu 7.2 traps them): tools/cross/ppc-sysroot.py
ifeq ($(CROSS_ARCH),powerpc)
$(BUILD)/sysroot/.complete: tools/cross/ppc-sysroot.py
	$(call msg,SYSROOT,$(BUILD)/sysroot)
	$(Q)mkdir -p $(BUILD)
	$(Q)$(PYTHON) tools/cross/ppc-sysroot.py /usr/$(CROSS_T) $(BUILD)/sysroot >$(BUILD)/sysroot.log
	$(Q)touch $@
all: $(BUILD)/sysroot/.complete
endif
endif
XCHECK_LIBS := $(foreach l,config control common,$(BUILD)/lib/libdbw_$(l).a)
$(BUILD)/bin/dbw-ctl-xcheck: $(BUILD)/obj/tests/ctl_xcheck_main.o $(XCHECK_LIBS)
	$(call msg,LINK,$@)
	@mkdir -p $(dir $@)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $< $(XCHECK_LIBS) $(LIBS)
all: $(BUILD)/bin/dbw-ctl-xcheck
.PHONY: test-cross can-vectors
test-cross:
	$(Q)BUILD=$(BUILD) tools/run-tests.sh cross
can-vectors: $(BUILD)/tests/test_can_vectors
	$(Q)$(BUILD)/tests/test_can_vectors --write tests/vectors/can_frames.tsv
# ---- end cross builds ---------------------------------------------------------

BUILD    ?= build
PREFIX   ?= /usr/local
DESTDIR  ?=
CC       ?= cc
CXX      ?= g++
CFLAGS   ?= -O2 -g
CXXFLAGS ?= -O2 -g
LDFLAGS  ?=
PYTHON   ?= python3

# ---- sanitizer builds (issue 13) ----------------------------------------------
# SAN=address,undefined or SAN=thread (any -fsanitize= list): the whole tree in
# its own directory $(BUILD)/san-<list with - for ,> (build/san-address-undefined),
# -O1 -g -fno-omit-frame-pointer, every finding fatal (-fno-sanitize-recover=all:
# a UBSan report fails its test). `make test SAN=..` runs the unit and HIL stages there
# (see the test target); the venv is the normal build's. The runtime options
# below are exported to every recipe (only a sanitizer runtime reads them);
# TSan's suppressions (a race inside a dependency, never ours) are tests/tsan.supp.
SAN ?=
comma := ,
ifneq ($(strip $(SAN)),)
SAN_NAME  := $(subst $(comma),-,$(strip $(SAN)))
SAN_BASE  := $(BUILD)
ifeq ($(findstring /san-$(SAN_NAME),/$(BUILD)),)
override BUILD := $(BUILD)/san-$(SAN_NAME)
else
SAN_BASE  := $(patsubst /%,%,$(firstword $(subst /san-$(SAN_NAME), ,/$(BUILD))))
endif
SAN_FLAGS := -fsanitize=$(strip $(SAN)) -fno-sanitize-recover=all -fno-omit-frame-pointer -O1 -g
override CFLAGS   += $(SAN_FLAGS)
override CXXFLAGS += $(SAN_FLAGS)
override LDFLAGS  += -fsanitize=$(strip $(SAN))
endif
export ASAN_OPTIONS  ?= detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1
# LeakSanitizer's suppressions (tests/lsan.supp: none today; a leak of ours is fixed, never suppressed)
export LSAN_OPTIONS  ?= suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS ?= print_stacktrace=1:halt_on_error=1
ifeq ($(findstring tests/tsan.supp,$(TSAN_OPTIONS)),)
export TSAN_OPTIONS := suppressions=$(CURDIR)/tests/tsan.supp:second_deadlock_stack=1$(if $(TSAN_OPTIONS),:$(TSAN_OPTIONS))
endif
# ---- end sanitizer builds ----------------------------------------------------------

ifeq ($(origin CC),default)
CC := cc
endif
ifeq ($(origin CXX),default)
CXX := g++
endif

ifeq ($(V),1)
Q :=
msg = @true
else
Q := @
msg = @printf '  %-6s %s\n' $(1) $(2)
endif

PKGS      := eigen3 nlopt CycloneDDS cmocka inih libsystemd
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs $(PKGS) 2>/dev/null)

WARN      := -Wall -Wextra -Werror
GEN       := $(BUILD)/gen
INCS      := -Isrc -Ihil -I$(GEN)
DEPFLAGS   = -MMD -MP
ALL_CFLAGS   = -std=c11 -D_GNU_SOURCE $(WARN) $(DEPFLAGS) $(INCS) $(PKG_CFLAGS) $(CFLAGS)
ALL_CXXFLAGS = -std=c++17 -D_GNU_SOURCE $(WARN) $(DEPFLAGS) $(INCS) $(PKG_CFLAGS) \
               -fno-exceptions -fno-rtti $(CXXFLAGS)
LIBS         = $(PKG_LIBS) -lpthread -lm

VENV      := $(if $(SAN_BASE),$(SAN_BASE),$(BUILD))/venv
VENV_PY   := $(VENV)/bin/python
VENV_STAMP := $(VENV)/.stamp-$(shell cksum < tools/requirements.txt | cut -d' ' -f1)
CANTOOLS  := $(VENV)/bin/cantools

# ---- generated codec (never committed) --------------------------------------
DBC       := can_dbc/minibaja.dbc
GEN_CODEC := $(GEN)/minibaja.c $(GEN)/minibaja.h
# descriptor table (tools/gen_can_table.py): IDs, timing, E2E, signal limits
GEN_TABLE := $(GEN)/minibaja_table.c $(GEN)/minibaja_table.h

# ---- operator IDL (issue 6): idlc -> $(GEN)/dbw_msgs.{c,h}, into libdbw_operator.a
IDL_OP    := src/operator/dbw_msgs.idl
IDLC      ?= idlc
$(GEN)/dbw_msgs.c $(GEN)/dbw_msgs.h &: $(IDL_OP)
	$(call msg,IDLC,$(IDL_OP))
	@mkdir -p $(GEN)
	$(Q)$(IDLC) -o $(GEN) $(IDL_OP)
$(BUILD)/obj/gen/dbw_msgs.o: $(GEN)/dbw_msgs.c $(GEN)/dbw_msgs.h
	$(call msg,CC,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CC) $(ALL_CFLAGS) -c -o $@ $<
# DDS Security test PKI (issue 6): made on the host at build time, keys stay in $(BUILD)/security
$(BUILD)/security/.complete: hil/security/make-pki.sh hil/security/governance.xml
	$(call msg,PKI,$(BUILD)/security)
	$(Q)hil/security/make-pki.sh $(BUILD)/security >/dev/null
# the generated header exists before any object that may include it
$(patsubst %.c,$(BUILD)/obj/%.o,$(wildcard src/operator/*.c src/gateway/*.c tests/op_*.c tests/test_op_*.c)): $(GEN)/dbw_msgs.h

# ---- libraries: one per folder ---------------------------------------------
LIBDIRS := src/common src/config src/can src/control src/estimation src/sched src/gateway \
           src/operator src/sim hil/plant
srcs_of  = $(filter-out %_main.c %_main.cpp $(CROSS_LEAVE_OUT),$(wildcard $(1)/*.c $(1)/*.cpp))
objs_of  = $(patsubst %,$(BUILD)/obj/%.o,$(basename $(call srcs_of,$(1))))
libname  = $(BUILD)/lib/libdbw_$(notdir $(1)).a

define LIB_template
$(call libname,$(1)): $(call objs_of,$(1)) $(if $(filter src/can,$(1)),$(BUILD)/obj/gen/minibaja.o $(BUILD)/obj/gen/minibaja_table.o) $(if $(filter src/operator,$(1)),$(BUILD)/obj/gen/dbw_msgs.o)
	$$(call msg,AR,$$@)
	@mkdir -p $$(dir $$@)
	$(Q)rm -f $$@ && ar rcs $$@ $$^
endef
$(foreach d,$(LIBDIRS),$(eval $(call LIB_template,$(d))))

# link order: dependants first (config before control: the vehicle file calls ctl_vehicle_validate)
LINK_ORDER := gateway operator sim plant estimation sched config control can common
ALL_LIBS    = $(foreach l,$(LINK_ORDER),$(BUILD)/lib/libdbw_$(l).a)

# ---- programs ---------------------------------------------------------------
# name : main source
PROGRAMS := dbw-gatewayd:src/gateway/gatewayd_main.c \
            dbw-console:src/operator/console_main.c \
            dbw-sim:src/sim/sim_main.c \
            dbw-plant:hil/plant/plant_main.c \
            dbw-plant-driver:hil/plant/plant_driver_main.c \
            dbw-canprobe:src/can/canprobe_main.c \
            dbw-op-peer:tests/op_peer_main.c \
            dbw-bench-ctl:tests/bench_ctl_main.c \
            dbw-bench-qp:tests/bench_qp_main.c \
            dbw-bench-rx:tests/bench_rx_main.c \
            dbw-bench-auth:tests/bench_auth_main.c \
            dbw-truth-metrics:tests/truth_metrics_main.c \
            dbw-timer-witness:tests/timer_witness_main.c
prog_name = $(word 1,$(subst :, ,$(1)))
prog_main = $(word 2,$(subst :, ,$(1)))
EXISTING_PROGRAMS := $(foreach p,$(PROGRAMS),$(if $(wildcard $(call prog_main,$(p))),$(p)))
BINS := $(foreach p,$(EXISTING_PROGRAMS),$(BUILD)/bin/$(call prog_name,$(p)))

define PROG_template
$(BUILD)/bin/$(call prog_name,$(1)): $(BUILD)/obj/$(basename $(call prog_main,$(1))).o $$(ALL_LIBS)
	$$(call msg,LINK,$$@)
	@mkdir -p $$(dir $$@)
	$(Q)$$(CXX) $$(LDFLAGS) -o $$@ $$< $$(ALL_LIBS) $$(LIBS)
endef
$(foreach p,$(EXISTING_PROGRAMS),$(eval $(call PROG_template,$(p))))

# ---- unit tests: tests/test_<module>.c, cmocka -------------------------------
TEST_SRCS := $(wildcard tests/test_*.c)
TEST_BINS := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRCS))

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(ALL_LIBS)
	$(call msg,LINK,$@)
	@mkdir -p $(dir $@)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $< $(ALL_LIBS) $(LIBS)

# ---- message authentication (issue 16; README "Message authentication"):
# src/can/dbw_can_secoc.c and dbw_can_auth.c use OpenSSL's libcrypto (Debian's
# libssl-dev), so every host program and test links it (static libraries: only
# those that call them pull the objects in). Cross builds leave both out.
CRYPTO_LIBS ?= $(or $(shell pkg-config --libs libcrypto 2>/dev/null),-lcrypto)
ifeq ($(CROSS),)
LIBS += $(CRYPTO_LIBS)
endif
# ---- end message authentication ---------------------------------------------------

# ---- sched (issue 5): task table checked and generated at build time ---------
# tools/schedgen.py (stdlib Python) runs the response-time analysis on
# src/sched/tasks.tbl, computes the ceilings and writes $(GEN)/dbw_task_table.{c,h}
# and $(GEN)/schedule-report.txt; an unschedulable table fails the build with
# the report. Every object waits for the generated header (order-only).
SCHED_TBL := src/sched/tasks.tbl
GEN_SCHED := $(GEN)/dbw_task_table.c $(GEN)/dbw_task_table.h
$(GEN_SCHED) &: $(SCHED_TBL) tools/schedgen.py
	$(call msg,GEN,$(SCHED_TBL))
	@mkdir -p $(GEN)
	$(Q)$(PYTHON) tools/schedgen.py --table $(SCHED_TBL) --out-c $(GEN)/dbw_task_table.c \
	    --out-h $(GEN)/dbw_task_table.h --report $(GEN)/schedule-report.txt
$(BUILD)/obj/gen/dbw_task_table.o: $(GEN)/dbw_task_table.c $(GEN)/dbw_task_table.h
	$(call msg,CC,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CC) $(ALL_CFLAGS) -c -o $@ $<
$(call libname,src/sched): $(BUILD)/obj/gen/dbw_task_table.o
$(foreach d,$(LIBDIRS),$(call objs_of,$(d))) $(patsubst tests/%.c,$(BUILD)/obj/tests/%.o,$(TEST_SRCS)) \
  $(foreach p,$(EXISTING_PROGRAMS),$(BUILD)/obj/$(basename $(call prog_main,$(p))).o): | $(GEN)/dbw_task_table.h
# ---- end sched -----------------------------------------------------------------

# ---- IDL constants (issue 14): operator/dbw_op_bridge.h takes its constants
# from the generated $(GEN)/dbw_msgs.h, and the gateway's headers include it:
# every object waits for it (order-only; -MMD records the real dependencies).
$(foreach d,$(LIBDIRS),$(call objs_of,$(d))) $(patsubst tests/%.c,$(BUILD)/obj/tests/%.o,$(TEST_SRCS)) \
  $(foreach p,$(EXISTING_PROGRAMS),$(BUILD)/obj/$(basename $(call prog_main,$(p))).o): | $(GEN)/dbw_msgs.h
# ---- end IDL constants -----------------------------------------------------------
# ---- version (issue 14): every program's --version (src/common/dbw_version.c) --
# `git describe` of the tree at build time, "unknown" outside a git checkout;
# $(GEN)/dbw_version_gen.h is rewritten only when the string changes.
DBW_VERSION := $(or $(shell git describe --tags --always --dirty 2>/dev/null),unknown)
$(GEN)/dbw_version_gen.h: FORCE
	@mkdir -p $(GEN)
	@printf '#define DBW_VERSION "%s"\n' '$(DBW_VERSION)' >$@.tmp
	@cmp -s $@.tmp $@ && rm -f $@.tmp || { mv $@.tmp $@; printf '  %-6s %s\n' GEN '$@ ($(DBW_VERSION))'; }
$(BUILD)/obj/src/common/dbw_version.o: $(GEN)/dbw_version_gen.h
.PHONY: FORCE
FORCE:
# ---- end version -----------------------------------------------------------------

# ---- generic compile rules ---------------------------------------------------
$(BUILD)/obj/%.o: %.c $(GEN)/minibaja.h $(GEN)/minibaja_table.h
	$(call msg,CC,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CC) $(ALL_CFLAGS) -c -o $@ $<

$(BUILD)/obj/%.o: %.cpp $(GEN)/minibaja.h $(GEN)/minibaja_table.h
	$(call msg,CXX,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CXX) $(ALL_CXXFLAGS) -c -o $@ $<

# cantools' generated code is not ours to lint beyond -Wall -Wextra.
$(BUILD)/obj/gen/minibaja.o: $(GEN)/minibaja.c $(GEN)/minibaja.h
	$(call msg,CC,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CC) $(ALL_CFLAGS) -c -o $@ $<

$(GEN)/minibaja.c $(GEN)/minibaja.h &: $(DBC) $(VENV_STAMP)
	$(call msg,GEN,$(DBC))
	@mkdir -p $(GEN)
	$(Q)$(CANTOOLS) generate_c_source --use-round --database-name minibaja -o $(GEN) $(DBC) >/dev/null

$(BUILD)/obj/gen/minibaja_table.o: $(GEN)/minibaja_table.c $(GEN)/minibaja_table.h $(GEN)/minibaja.h
	$(call msg,CC,$<)
	@mkdir -p $(dir $@)
	$(Q)$(CC) $(ALL_CFLAGS) -c -o $@ $<

$(GEN)/minibaja_table.c $(GEN)/minibaja_table.h &: $(DBC) tools/gen_can_table.py $(VENV_STAMP)
	$(call msg,GEN,$(GEN)/minibaja_table)
	@mkdir -p $(GEN)
	$(Q)$(VENV_PY) tools/gen_can_table.py --database-name minibaja -o $(GEN) $(DBC)

$(VENV_STAMP): tools/requirements.txt
	$(call msg,VENV,$(VENV))
	$(Q)rm -rf $(VENV) && $(PYTHON) -m venv $(VENV)
	$(Q)tools/cyclonedds-home.sh $(VENV)/cyclonedds-home # the Python cyclonedds builds against the system's libddsc (DDS Security)
	$(Q)CYCLONEDDS_HOME=$(abspath $(VENV))/cyclonedds-home $(VENV)/bin/pip install -q --disable-pip-version-check -r tools/requirements.txt
	$(Q)touch $@

# ---- top-level targets -------------------------------------------------------
.PHONY: all deps test unit-test hil-test clang-build bench bench-rt run install clean venv mutate
.DEFAULT_GOAL := all

all: $(BINS) $(TEST_BINS) $(BUILD)/security/.complete

venv: $(VENV_STAMP)

deps:
	$(Q)tools/deps.sh
	$(Q)$(MAKE) --no-print-directory venv

unit-test: all
	$(Q)BUILD=$(BUILD) tools/run-tests.sh unit

hil-test: all
	$(Q)BUILD=$(BUILD) tools/run-tests.sh hil

# The tracking suite (issue 12): every controller of hil/track/controllers.tsv on
# every path of hil/track/suite.tsv at 1 and 2.77 m/s; not part of make test
# (tests/test_track.sh is its fast subset). TRACK_ARGS: e.g. --split heldout.
.PHONY: track
TRACK_ARGS ?=
track: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) $(BUILD)/bin/dbw-sim
	$(Q)$(VENV_PY) tools/track.py --sim $(BUILD)/bin/dbw-sim --suite hil/track/suite.tsv \
	    --controllers hil/track/controllers.tsv --out $(BUILD)/track $(TRACK_ARGS)

# Parallel by default for the top-level jobs (JOBS=1 for a serial build).
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

clang-build:
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) BUILD=$(BUILD)/clang CC=clang CXX=clang++ all

# make test SAN=...: the unit and HIL stages on the sanitizer tree (no clang
# build, no second sanitizer pass); plain make test includes the ASan+UBSan
# unit pass (run-tests.sh's san stage).
test: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all
	$(Q)BUILD=$(BUILD) JOBS=$(JOBS) tools/run-tests.sh $(if $(strip $(SAN)),sanitized,all)

bench: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all $(PRELOAD_ALLOC)
	$(Q)BUILD=$(BUILD) tools/bench.sh

# make bench's real-time step alone (one hil/vm boot): its rows, then the
# table of each task's release latency p50/p99/max beside cyclictest's
bench-rt: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all $(PRELOAD_ALLOC)
	$(Q)rc=0; BUILD=$(BUILD) tools/bench.sh --step rt || rc=$$?; \
	    sed -n '/^# release latency/,/^$$/p' $(BUILD)/bench/rt.txt; exit $$rc

# LD_PRELOAD heap counter per thread (make bench: tools/bench-rt.sh); the
# host's compiler, no sanitizer and no CFLAGS of the tree (it replaces malloc)
PRELOAD_ALLOC := $(BUILD)/lib/dbw-alloc-count.so
$(PRELOAD_ALLOC): tests/alloc_count_preload.c
	$(call msg,CC,$@)
	@mkdir -p $(dir $@)
	$(Q)cc -std=c11 -D_GNU_SOURCE $(WARN) -O2 -fPIC -shared -o $@ $< -ldl

run: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all
	$(Q)BUILD=$(BUILD) hil/run exp2-s-path-mpc --out $(BUILD)/run/exp2

# ---- mutation testing (issue 11), not part of make test ------------------------
# tools/mutate.py with universalmutator in its own venv (make test's is unchanged).
# Options: MUTATE_MODULES=a,b (default all) MUTATE_MAX=40 (built mutants per module)
# MUTATE_SEED=1 MUTATE_JOBS=1; python3 tools/mutate.py --list names the modules.
MUTATE_VENV    := $(BUILD)/venv-mutate
MUTATE_STAMP   := $(MUTATE_VENV)/.stamp-$(shell cksum < tools/requirements-mutate.txt | cut -d' ' -f1)
MUTATE_MODULES ?= all
MUTATE_MAX     ?= 40
MUTATE_SEED    ?= 1
MUTATE_JOBS    ?= 1
$(MUTATE_STAMP): tools/requirements-mutate.txt
	$(call msg,VENV,$(MUTATE_VENV))
	$(Q)rm -rf $(MUTATE_VENV) && $(PYTHON) -m venv $(MUTATE_VENV)
	$(Q)$(MUTATE_VENV)/bin/pip install -q --disable-pip-version-check -r tools/requirements-mutate.txt
	$(Q)touch $@

mutate: $(VENV_STAMP) $(MUTATE_STAMP)
	$(Q)$(PYTHON) tools/mutate.py --build $(BUILD) --modules $(MUTATE_MODULES) --max $(MUTATE_MAX) \
	    --seed $(MUTATE_SEED) --jobs $(MUTATE_JOBS)

# ---- fuzzing (issue 13): tests/fuzz/fuzz_*.c, libFuzzer; README "Fuzzing" -------
# Built by clang with -fsanitize=fuzzer,address,undefined in a build of its own
# (BUILD=$(BUILD)/fuzz: its objects and libraries; the venv is the main one's).
#   make fuzz FUZZ_S=300   each target for FUZZ_S s, one after another, niced
#                          (tools/fuzz.sh; corpus growth and crash files in
#                          $(BUILD)/fuzz/, never in the repo; FUZZ_TARGETS="fuzz_can ...")
#   make fuzz-build        the targets only ($(BUILD)/fuzz/fuzzers/)
# make test runs each for 20 s (tests/test_fuzz.sh), or counts one skip
# naming the missing libFuzzer runtime (libclang-rt-14-dev, make deps).
.PHONY: fuzz fuzz-build
FUZZ_S       ?= 300
FUZZ_NAMES   := $(basename $(notdir $(wildcard tests/fuzz/fuzz_*.c)))
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
FUZZ_MAKE     = $(MAKE) --no-print-directory -j$(JOBS) BUILD=$(BUILD)/fuzz VENV=$(VENV) CC=clang CXX=clang++ \
                CFLAGS="-O1 -g $(FUZZ_SAN) -fsanitize=fuzzer-no-link" \
                CXXFLAGS="-O1 -g $(FUZZ_SAN) -fsanitize=fuzzer-no-link" LDFLAGS="$(FUZZ_SAN)"
$(BUILD)/fuzzers/fuzz_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(ALL_LIBS)
	$(call msg,LINK,$@)
	@mkdir -p $(dir $@)
	$(Q)$(CXX) $(LDFLAGS) -fsanitize=fuzzer -o $@ $< $(ALL_LIBS) $(LIBS)
$(patsubst %,$(BUILD)/obj/tests/fuzz/%.o,$(FUZZ_NAMES)): | $(GEN)/dbw_task_table.h $(GEN)/dbw_msgs.h
# (fuzz-bins: the targets, made inside the fuzz build's own make)
.PHONY: fuzz-bins
fuzz-bins: $(patsubst %,$(BUILD)/fuzzers/%,$(FUZZ_NAMES))
	@:
fuzz-build: $(VENV_STAMP)
	$(Q)$(FUZZ_MAKE) fuzz-bins
fuzz: fuzz-build
	$(Q)BUILD=$(BUILD) FUZZ_S=$(FUZZ_S) tools/fuzz.sh
# ---- end fuzzing -----------------------------------------------------------------

# ---- fault soak (issue 13 item 5), not part of make test ------------------------
# tools/soak.py in ONE hil/vm boot: back-to-back HIL runs, each with a random fault of
# hil/soak/faults.ini (README "Fault soak"). SOAK_S=600 (seconds of runs), SOAK_SEED
# (default: drawn and printed), SOAK_FAULTS=a,b (only these). Writes $(BUILD)/soak/.
.PHONY: soak
SOAK_S      ?= 600
SOAK_SEED   ?=
SOAK_FAULTS ?=
soak: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all
	$(Q)BUILD=$(BUILD) SOAK_S=$(SOAK_S) SOAK_SEED=$(SOAK_SEED) SOAK_FAULTS=$(SOAK_FAULTS) \
	    hil/vm -- $(PYTHON) tools/soak.py

# ---- install (issues 5, 14) ----------------------------------------------------
# make install: the vehicle's programs (daemon, console, bus probe), the unit
# (@PREFIX@ @SYSCONFDIR@ @CAN_IF@ substituted), the systemd-networkd file of
# the CAN link, the default config (never overwritten) naming the installed
# vehicle file and CAN_IF, the vehicle file, the DBC, the docs.
# make install-hil: the HIL programs (dbw-plant and the stand-ins) besides.
SYSCONFDIR ?= /etc
UNITDIR    ?= $(PREFIX)/lib/systemd/system
NETWORKDIR ?= $(PREFIX)/lib/systemd/network
CAN_IF     ?= can0
INSTALL_BINS     := dbw-gatewayd dbw-console dbw-canprobe
INSTALL_HIL_BINS := dbw-plant dbw-plant-driver dbw-op-peer dbw-sim dbw-truth-metrics dbw-bench-ctl
subst_install = sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' -e 's|@CAN_IF@|$(CAN_IF)|g'
.PHONY: install-hil
# (only what it installs is built: not the tests)
install: $(addprefix $(BUILD)/bin/,$(INSTALL_BINS)) $(GEN_CODEC)
	install -d $(DESTDIR)$(PREFIX)/bin
	install -m 0755 $(addprefix $(BUILD)/bin/,$(INSTALL_BINS)) $(DESTDIR)$(PREFIX)/bin/
	install -d $(DESTDIR)$(PREFIX)/share/dbw $(DESTDIR)$(PREFIX)/share/doc/dbw $(DESTDIR)$(UNITDIR) \
	    $(DESTDIR)$(NETWORKDIR) $(DESTDIR)$(SYSCONFDIR)/dbw
	install -m 0644 $(DBC) src/control/params/minibaja.ini $(DESTDIR)$(PREFIX)/share/dbw/
	install -m 0644 README.md $(DESTDIR)$(PREFIX)/share/doc/dbw/
	install -m 0644 src/operator/README.md $(DESTDIR)$(PREFIX)/share/doc/dbw/README-operator.md
	$(subst_install) src/gateway/dbw-gatewayd.service.in >$(DESTDIR)$(UNITDIR)/dbw-gatewayd.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/dbw-gatewayd.service
	$(subst_install) src/gateway/80-dbw-can.network.in >$(DESTDIR)$(NETWORKDIR)/80-dbw-$(CAN_IF).network
	chmod 0644 $(DESTDIR)$(NETWORKDIR)/80-dbw-$(CAN_IF).network
	[ -e $(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini ] || { sed -e 's#/usr/local/share/dbw/#$(PREFIX)/share/dbw/#' \
	    -e 's#^interface = can0$$#interface = $(CAN_IF)#' src/gateway/dbw-gatewayd.ini \
	    >$(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini && chmod 0644 $(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini; }

install-hil: install $(addprefix $(BUILD)/bin/,$(INSTALL_HIL_BINS))
	install -m 0755 $(addprefix $(BUILD)/bin/,$(INSTALL_HIL_BINS)) $(DESTDIR)$(PREFIX)/bin/
# ---- end install -----------------------------------------------------------------

# dbw-sim --tune (issue 12): fit the tune file's parameters on the suite's train
# rows, report shipped vs tuned on the held-out rows (README "Tuning a controller").
# Writes $(BUILD)/tune/NAME.md (the report) and NAME.tuned.ini (the snippet);
# never writes into the vehicle's files.
TUNE     ?= hil/tune/lgpc.ini
TUNE_DIR := $(BUILD)/tune
.PHONY: tune
tune: $(BUILD)/bin/dbw-sim
	@mkdir -p $(TUNE_DIR)
	$(Q)$(BUILD)/bin/dbw-sim --tune $(TUNE) --tune-out $(TUNE_DIR)/$(basename $(notdir $(TUNE))).tuned.ini \
	    >$(TUNE_DIR)/$(basename $(notdir $(TUNE))).md
	$(Q)cat $(TUNE_DIR)/$(basename $(notdir $(TUNE))).md
	@echo "(report: $(TUNE_DIR)/$(basename $(notdir $(TUNE))).md, snippet: $(TUNE_DIR)/$(basename $(notdir $(TUNE))).tuned.ini)"

# ---- habits (issue 14): help, compile_commands.json, format, README TOC --------
# `make format` rewrites src/ tests/ hil/ with .clang-format; `make
# format-check` only reports (clang-format --dry-run -Werror); make test runs
# it (run-tests.sh's format check).
FORMAT_FILES = $(shell find src tests hil \( -name '*.c' -o -name '*.h' -o -name '*.cpp' -o -name '*.hpp' \) | sort)
.PHONY: help format format-check compile_commands.json readme-toc
help:
	@echo 'dbw: make TARGET [BUILD=dir] [V=1] [JOBS=n] (README.md says more)'
	@echo '  all (default)   every library, program and test binary into $$(BUILD) (build/)'
	@echo '  deps            install what is missing (apt-get as root) and the Python venv'
	@echo '  test            deps, build, unit tests, clang build, HIL tests in hil/vm (~20 min)'
	@echo '  unit-test       the unit tests and host test scripts only'
	@echo '  hil-test        the HIL tests only (HIL_TESTS="test_x ..." to pick)'
	@echo '  clang-build     the tree with clang -Wall -Wextra -Werror into $$(BUILD)/clang'
	@echo '  run             exp2 over real SocketCAN with a report (build/run/exp2)'
	@echo '  bench           benchmarks (not part of the tests)'
	@echo '  bench-rt        the real-time benchmark alone (release latency beside cyclictest, allocations)'
	@echo '  track           the tracking suite (TRACK_ARGS=...)'
	@echo '  tune            dbw-sim --tune with TUNE=hil/tune/NAME.ini'
	@echo '  mutate          mutation testing (MUTATE_MODULES, MUTATE_MAX, ...)'
	@echo '  install         PREFIX, DESTDIR, SYSCONFDIR honoured'
	@echo '  compile_commands.json  the clang tooling database (clangd, clang-tidy)'
	@echo '  format          reformat src/ tests/ hil/ with .clang-format'
	@echo '  format-check    list the files .clang-format would change (fails if any)'
	@echo '  readme-toc      rewrite the table of contents of README.md'
	@echo '  venv            the Python venv only (build/venv)'
	@echo '  clean           remove $$(BUILD)'

# from the compile commands make really runs (make -Bn; nothing is built); the
# generated sources must exist for clangd to follow them: after `make`.
compile_commands.json:
	$(Q)MAKE="$(MAKE)" $(PYTHON) tools/compile-commands.py BUILD=$(BUILD) >$@.tmp && mv $@.tmp $@

format:
	$(Q)clang-format -i $(FORMAT_FILES)

format-check:
	$(Q)mkdir -p $(BUILD); clang-format --dry-run -Werror $(FORMAT_FILES) 2>$(BUILD)/format-check.log; rc=$$?; \
	  n=$$(grep -o '^[^:]*:[0-9]*:[0-9]*: error' $(BUILD)/format-check.log | cut -d: -f1 | sort -u | wc -l); \
	  echo "format-check: $$n of $(words $(FORMAT_FILES)) files differ from .clang-format (details: $(BUILD)/format-check.log)"; exit $$rc

readme-toc:
	$(Q)$(PYTHON) tools/readme-toc.py README.md
# ---- end habits -------------------------------------------------------------------

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
.SECONDARY:
