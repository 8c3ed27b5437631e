# dbw: drive-by-wire HIL gateway. Plain GNU make; see README.md.
#
#   make            build every library and program into $(BUILD)
#   make deps       install what is missing (apt-get as root), make the venv
#   make test       unit tests, clang build, HIL tests inside hil/vm
#   make bench      benchmarks (not part of the tests)
#   make mutate     mutation testing of the core on the unit tests (not part of the tests)
#   make run        exp2 over real SocketCAN with a report (the shipped controller, mpc)
#   make install    PREFIX/DESTDIR honoured
#   V=1             show every command
#
# Layout: one static library per folder under src/ (and hil/plant); files named
# *_main.c / *_main.cpp are program entry points and stay out of the libraries.

BUILD    ?= build
PREFIX   ?= /usr/local
DESTDIR  ?=
CC       ?= cc
CXX      ?= g++
CFLAGS   ?= -O2 -g
CXXFLAGS ?= -O2 -g
LDFLAGS  ?=
PYTHON   ?= python3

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

VENV      := $(BUILD)/venv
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
srcs_of  = $(filter-out %_main.c %_main.cpp,$(wildcard $(1)/*.c $(1)/*.cpp))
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
            dbw-truth-metrics:tests/truth_metrics_main.c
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
	$(Q)$(VENV)/bin/pip install -q --disable-pip-version-check -r tools/requirements.txt
	$(Q)touch $@

# ---- top-level targets -------------------------------------------------------
.PHONY: all deps test unit-test hil-test clang-build bench run install clean venv mutate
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

test: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all
	$(Q)BUILD=$(BUILD) tools/run-tests.sh all

bench: deps
	$(Q)$(MAKE) --no-print-directory -j$(JOBS) all
	$(Q)BUILD=$(BUILD) tools/bench.sh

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

# dbw-gatewayd (issue 5): unit with @PREFIX@/@SYSCONFDIR@ substituted, default
# config (never overwritten) naming the installed vehicle file, vehicle file, DBC, README.
SYSCONFDIR ?= /etc
UNITDIR    ?= $(PREFIX)/lib/systemd/system
install: all
	install -d $(DESTDIR)$(PREFIX)/bin
	$(foreach b,$(filter-out %/dbw-canprobe %/dbw-truth-metrics,$(BINS)),install -m 0755 $(b) $(DESTDIR)$(PREFIX)/bin/ &&) true
	install -d $(DESTDIR)$(PREFIX)/share/dbw $(DESTDIR)$(PREFIX)/share/doc/dbw $(DESTDIR)$(UNITDIR) $(DESTDIR)$(SYSCONFDIR)/dbw
	install -m 0644 $(DBC) src/control/params/minibaja.ini $(DESTDIR)$(PREFIX)/share/dbw/
	install -m 0644 README.md $(DESTDIR)$(PREFIX)/share/doc/dbw/
	sed -e 's#@PREFIX@#$(PREFIX)#g' -e 's#@SYSCONFDIR@#$(SYSCONFDIR)#g' src/gateway/dbw-gatewayd.service.in >$(DESTDIR)$(UNITDIR)/dbw-gatewayd.service
	chmod 0644 $(DESTDIR)$(UNITDIR)/dbw-gatewayd.service
	[ -e $(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini ] || { sed -e 's#/usr/local/share/dbw/#$(PREFIX)/share/dbw/#' src/gateway/dbw-gatewayd.ini >$(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini && chmod 0644 $(DESTDIR)$(SYSCONFDIR)/dbw/dbw-gatewayd.ini; }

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

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
.SECONDARY:
