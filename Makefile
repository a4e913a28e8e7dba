# OpenMotion - one Makefile. `make` builds build/openmotion; `make test` runs everything
# CI runs. Variants: OM_REAL=float|double, SAN=1 (ASan+UBSan); each builds in build/<variant>/.
# Feature fragments (cross builds, port layer, fuzzing...) live in tools/mk/*.mk.

OM_REAL ?= float
SAN ?=
# SIZE=1: the library at -Os, as `make size` measures it (size-build code paths, __OPTIMIZE_SIZE__)
SIZE ?=
# OWNMATH=1: float math by the library's own kernels instead of libm (OM_OWN_FLOAT_MATH=1, om_math.h),
# and the MEKF's Cortex-M FPU path for its attitude rows (OM_MEKF_SCALAR_ATT=1, om_mekf.c), so
# that the host's unit tests run both forms
OWNMATH ?=
# FREESTANDING=1: C compiled -ffreestanding (OM_FREESTANDING: no libm, own float kernels and
# square root, builtin memcpy/memset), the code path of the RV32IMAC build, run on the host
FREESTANDING ?=
V := $(OM_REAL)$(if $(SAN),-san,)$(if $(SIZE),-os,)$(if $(OWNMATH),-ownmath,)$(if $(FREESTANDING),-freestanding,)
B := build/$(V)

CC := gcc
CXX := g++
WARN_C := -std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow \
          -Wstrict-prototypes -Wmissing-prototypes -Wundef -Wvla -Werror
WARN_CXX := -std=c++17 -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow \
            -Wundef -Wvla -Werror
DEFS := $(if $(filter double,$(OM_REAL)),-DOM_REAL_DOUBLE=1,)$(if $(OWNMATH), -DOM_OWN_FLOAT_MATH=1 -DOM_MEKF_SCALAR_ATT=1,)
OPT := $(if $(SIZE),-Os,-O2)
# Debug info: full for the C library and port code (small), line tables only for the C++ host
# side. Full -g on the Eigen references made every test program ~100 MB and a `make test` tree
# ~8 GB, which filled CI's disk; -g1 keeps file:line in sanitizer and gdb backtraces at 1/8 the
# size. `make CXXDBG=-g` for full C++ debug info.
CDBG ?= -g
CXXDBG ?= -g1
SAN_ON := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
SANFLAGS := $(if $(SAN),$(SAN_ON))
INC := -Ilib/include -Iport -Ihost -Itest
EIGEN := -isystem /usr/include/eigen3
USB_CFLAGS := $(shell pkg-config --cflags libusb-1.0 2>/dev/null)
USB_LIBS := $(shell pkg-config --libs libusb-1.0 2>/dev/null)
CFLAGS_ALL := $(WARN_C) $(OPT) $(CDBG) $(DEFS) $(SANFLAGS) $(INC) $(if $(FREESTANDING),-ffreestanding) -MMD -MP
CXXFLAGS_ALL := $(WARN_CXX) $(OPT) $(CXXDBG) $(DEFS) $(SANFLAGS) $(INC) $(EIGEN) $(USB_CFLAGS) -MMD -MP
LDLIBS := $(USB_LIBS) -lm -lpthread

LIB_SRC := $(wildcard lib/src/*.c)
PORT_SRC := $(wildcard port/*.c)
PORTHOST_SRC := $(wildcard port/host/*.c)
HOST_CXX := $(filter-out host/cli/main.cpp,$(wildcard host/*/*.cpp))
HOST_C := $(wildcard host/*/*.c)
UNIT_SRC := $(wildcard test/unit/*.c)
CXXTEST_SRC := $(wildcard test/scenario/*.cpp test/ref/*.cpp)
SCRIPT_TESTS := $(wildcard test/e2e/*.sh)

LIB_OBJ := $(LIB_SRC:%.c=$(B)/obj/%.o)
PORT_OBJ := $(PORT_SRC:%.c=$(B)/obj/%.o)
PORTHOST_OBJ := $(PORTHOST_SRC:%.c=$(B)/obj/%.o)
HOST_OBJ := $(HOST_CXX:%.cpp=$(B)/obj/%.o) $(HOST_C:%.c=$(B)/obj/%.o)
UNIT_BIN := $(UNIT_SRC:test/unit/%.c=$(B)/test/%)
CXXTEST_BIN := $(patsubst test/%.cpp,$(B)/test/%,$(CXXTEST_SRC))

LIBOM := $(B)/libopenmotion.a
LIBPORT := $(B)/libomport.a

.PHONY: all test check check-unit check-build demo bench mc clean help
all: build/openmotion

help:
	@echo "make            build build/openmotion"
	@echo "make test       everything CI runs (float, double, ASan+UBSan, cross, symbol checks)"
	@echo "make demo       simulate, fuse and score a log; also a real BROAD trial if ../shared exists"
	@echo "make bench      paper Table 2: ns/update of every filter vs a textbook Mahony update"
	@echo "make mc         paper section 5.2 Monte-Carlo scores (s1, s2) and Figure 3 PNG"
	@echo "make cross      Cortex-M / RISC-V builds;  make size  footprint table + build/size.tsv"
	@echo "make test-qemu  unit tests on emulated Cortex-M4F/M3 and insn/update of every filter"
	@echo "make qemu-trials  the insn/update benchmark on every shared BROAD trial, and the max"
	@echo "make qemu-profile FILTER=mekf  that filter's emulated insn/update by function"
	@echo "variants        OM_REAL=double, SAN=1, SIZE=1 (-Os), OWNMATH=1 (own float kernels, no libm),"
	@echo "                FREESTANDING=1 (-ffreestanding); e.g. make check-unit FREESTANDING=1"

$(B)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -c $< -o $@

$(B)/obj/%.o: %.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS_ALL) -c $< -o $@

$(LIBOM): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(LIBPORT): $(PORT_OBJ) $(PORTHOST_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@ && ar rcs $@ $^

$(B)/openmotion: $(B)/obj/host/cli/main.o $(HOST_OBJ) $(LIBPORT) $(LIBOM)
	$(CXX) $(SANFLAGS) -o $@ $(B)/obj/host/cli/main.o $(HOST_OBJ) $(LIBPORT) $(LIBOM) $(LDLIBS)

build/openmotion: $(B)/openmotion
	@if [ "$(V)" = float ]; then cp $< $@; fi

# C unit tests: one program per test/unit/test_*.c, library and portable port code only
$(B)/test/%: test/unit/%.c $(LIBPORT) $(LIBOM)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -o $@ $< $(LIBPORT) $(LIBOM) $(LDLIBS)

# C++ tests (scenario, Eigen reference cross-checks): linked with all host objects
$(B)/test/scenario/%: $(B)/obj/test/scenario/%.o $(HOST_OBJ) $(LIBPORT) $(LIBOM)
	@mkdir -p $(dir $@)
	$(CXX) $(SANFLAGS) -o $@ $< $(HOST_OBJ) $(LIBPORT) $(LIBOM) $(LDLIBS)
$(B)/test/ref/%: $(B)/obj/test/ref/%.o $(HOST_OBJ) $(LIBPORT) $(LIBOM)
	@mkdir -p $(dir $@)
	$(CXX) $(SANFLAGS) -o $@ $< $(HOST_OBJ) $(LIBPORT) $(LIBOM) $(LDLIBS)

check-build: $(B)/openmotion $(UNIT_BIN) $(CXXTEST_BIN)

# One variant's suite. Double and sanitizer variants run the same tests with OM_TEST_QUICK=1
# (tests shorten long soaks there, never skip their assertions).
check: check-build
	@OM_BIN=$(CURDIR)/$(B)/openmotion OM_REAL=$(OM_REAL) OM_VARIANT=$(V) \
	 OM_SHARED=$${OM_SHARED:-$(CURDIR)/../shared} \
	 $(if $(filter float,$(V)),,OM_TEST_QUICK=1) \
	 tools/run_tests.sh $(V) $(UNIT_BIN) $(CXXTEST_BIN) $(SCRIPT_TESTS) | tee $(B)/check.log; \
	 exit $${PIPESTATUS[0]}

# the C unit tests alone (the size variant runs these: the library's own code at -Os)
check-unit: $(UNIT_BIN)
	@OM_REAL=$(OM_REAL) OM_VARIANT=$(V) OM_SHARED=$${OM_SHARED:-$(CURDIR)/../shared} OM_TEST_QUICK=1 \
	 tools/run_tests.sh $(V) $(UNIT_BIN) | tee $(B)/check.log; exit $${PIPESTATUS[0]}

TEST_EXTRA ?=
test:
	@rm -f build/test-summary.txt
	$(MAKE) -j2 check-build OM_REAL=float
	$(MAKE) check OM_REAL=float
	$(MAKE) -j2 check-build OM_REAL=double
	$(MAKE) check OM_REAL=double
	$(MAKE) -j2 check-build SAN=1
	$(MAKE) check SAN=1
	$(MAKE) -j2 check-unit SIZE=1
	$(MAKE) -j2 check-unit OWNMATH=1
	$(MAKE) -j2 check-unit FREESTANDING=1
	$(MAKE) $(TEST_EXTRA)
	@tools/sum_tests.sh build/float/check.log build/double/check.log build/float-san/check.log \
	 build/float-os/check.log build/float-ownmath/check.log \
	 build/float-freestanding/check.log $(TEST_LOGS)

demo: build/openmotion
	@tools/demo.sh

bench: build/openmotion
	@tools/bench.sh $(BENCH_EXTRA)

clean:
	rm -rf build

SHELL := /bin/bash
-include tools/mk/*.mk
-include $(shell find $(B) -name '*.d' 2>/dev/null)
