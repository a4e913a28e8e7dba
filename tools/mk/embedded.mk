# embedded.mk - cross builds of lib/ for three MCU classes, the symbol checks on their
# objects, the footprint report (make size) and the emulated runs (make test-qemu).
#
#   cortex-m4f     arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
#                  -ffp-contract=fast: a*b+c as one fused VFMA (one rounding, so never less
#                  accurate), which is what GCC does by default in its GNU C modes and so what
#                  most firmware builds get; -std=c99 alone turns it off. Not -ffast-math: no
#                  reassociation, no finite-math assumptions (NaN checks stay valid).
#   cortex-m0plus  arm-none-eabi-gcc -mcpu=cortex-m0plus -mthumb (no FPU: float is soft-float)
#   rv32imac       riscv64-unknown-elf-gcc -march=rv32imac -mabi=ilp32 -ffreestanding: this
#                  toolchain has no libc and no libm (no C library headers at all), so the
#                  library builds there freestanding (OM_FREESTANDING, om_types.h): its own
#                  float kernels instead of libm, soft float from libgcc, memcpy/memset left
#                  to the environment as GCC requires of every freestanding one.
# All at -Os with the project's warnings (-Werror), -ffunction-sections -fdata-sections,
# -fstack-usage and -fcallgraph-info=su (read by tools/stack.py).
ARM_CC := arm-none-eabi-gcc
RV_CC := riscv64-unknown-elf-gcc
CROSS_WARN := $(WARN_C)
CROSS_COMMON := -Os -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su -Ilib/include -MMD -MP
CROSS_M4F := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffp-contract=fast
CROSS_M0P := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
CROSS_RV := -march=rv32imac -mabi=ilp32 -ffreestanding
CROSS_DIR := build/cross

# fixed-point path: must not contain soft-float calls nor libm/libc (checked on every target)
FIX_SRC := $(filter lib/src/om_fix.c lib/src/%_q31.c,$(LIB_SRC))

M4F_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f/%.o)
M0P_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m0plus/%.o)
RV_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o)
FIX_OBJ_ALL := $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f/%.o) $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m0plus/%.o) \
               $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o)

$(CROSS_DIR)/cortex-m4f/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CROSS_WARN) $(CROSS_M4F) $(CROSS_COMMON) -c $< -o $@
$(CROSS_DIR)/cortex-m4f-ownmath/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	@$(ARM_CC) $(CROSS_WARN) $(CROSS_M4F) $(CROSS_COMMON) -DOM_OWN_FLOAT_MATH=1 -c $< -o $@
$(CROSS_DIR)/cortex-m0plus/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CROSS_WARN) $(CROSS_M0P) $(CROSS_COMMON) -c $< -o $@
$(CROSS_DIR)/rv32imac/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(RV_CC) $(CROSS_WARN) $(CROSS_RV) $(CROSS_COMMON) -c $< -o $@

RV_LIB_OBJ := $(sort $(RV_OBJ) $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o))
$(CROSS_DIR)/cortex-m4f/libopenmotion.a: $(M4F_OBJ)
	@rm -f $@ && arm-none-eabi-ar rcs $@ $^
M4F_OWN_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f-ownmath/%.o)
$(CROSS_DIR)/cortex-m4f-ownmath/libopenmotion.a: $(M4F_OWN_OBJ)
	@rm -f $@ && arm-none-eabi-ar rcs $@ $^
$(CROSS_DIR)/cortex-m0plus/libopenmotion.a: $(M0P_OBJ)
	@rm -f $@ && arm-none-eabi-ar rcs $@ $^
$(CROSS_DIR)/rv32imac/libopenmotion.a: $(RV_LIB_OBJ)
	@rm -f $@ && riscv64-unknown-elf-ar rcs $@ $^

.PHONY: cross size check-symbols check-fixed-symbols test-qemu
cross: $(CROSS_DIR)/cortex-m4f/libopenmotion.a $(CROSS_DIR)/cortex-m0plus/libopenmotion.a $(CROSS_DIR)/rv32imac/libopenmotion.a
	@echo "cross: cortex-m4f $(words $(M4F_OBJ)), cortex-m0plus $(words $(M0P_OBJ)), rv32imac $(words $(RV_LIB_OBJ)) objects, warning-free"

# No heap and no double-precision math in any library object (M4F: double becomes __aeabi_d*);
# the fixed-point objects additionally call nothing but the library itself and libgcc's
# integer helpers, on all three targets (no soft-float, no libm, no libc).
check-symbols: cross
	@tools/check_symbols.sh $(M4F_OBJ) $(RV_OBJ) | tee $(CROSS_DIR)/check-symbols.log; exit $${PIPESTATUS[0]}
	@tools/check_symbols.sh --fixed $(FIX_OBJ_ALL) | tee $(CROSS_DIR)/check-fixed-symbols.log; exit $${PIPESTATUS[0]}

# footprint: readable table + build/size.tsv (see tools/size.py for the method)
size: cross $(CROSS_DIR)/cortex-m4f-ownmath/libopenmotion.a
	@python3 tools/size.py --out build/size.tsv \
	  --target cortex-m4f "$(ARM_CC) $(CROSS_M4F)" $(CROSS_DIR)/cortex-m4f \
	  --target cortex-m0plus "$(ARM_CC) $(CROSS_M0P)" $(CROSS_DIR)/cortex-m0plus \
	  --target rv32imac "$(RV_CC) $(CROSS_RV)" $(CROSS_DIR)/rv32imac
	@echo "with the library's own float kernels instead of libm (-DOM_OWN_FLOAT_MATH=1; not in size.tsv):"
	@python3 tools/size.py \
	  --target cortex-m4f "$(ARM_CC) $(CROSS_M4F) -DOM_OWN_FLOAT_MATH=1" $(CROSS_DIR)/cortex-m4f-ownmath

# float32 against double on shared data, every filter (test/e2e/float_vs_double.sh; it skips
# inside the variants' own `make check`, where it cannot rely on the other build)
.PHONY: float-vs-double
float-vs-double:
	@$(MAKE) --no-print-directory -j2 OM_REAL=float build/float/openmotion >/dev/null
	@$(MAKE) --no-print-directory -j2 OM_REAL=double build/double/openmotion >/dev/null
	@OM_SHARED=$${OM_SHARED:-$(CURDIR)/../shared} bash test/e2e/float_vs_double.sh | tee build/float-vs-double.log; \
	 exit $${PIPESTATUS[0]}

# the float build against one with the library's own float kernels instead of libm
# (OM_OWN_FLOAT_MATH=1), the same script and bounds
.PHONY: ownmath-vs-libm
ownmath-vs-libm:
	@$(MAKE) --no-print-directory -j2 OM_REAL=float build/float/openmotion >/dev/null
	@$(MAKE) --no-print-directory -j2 OM_REAL=float OWNMATH=1 build/float-ownmath/openmotion >/dev/null
	@OM_SHARED=$${OM_SHARED:-$(CURDIR)/../shared} OM_CMP_BIN=build/float-ownmath/openmotion \
	 OM_CMP_NAME=ownmath_vs_libm OM_CMP_LABEL="libm vs own kernels" OM_CMP_TRIAL=21_undisturbed_fast_combined \
	 bash test/e2e/float_vs_double.sh | tee build/ownmath-vs-libm.log; \
	 exit $${PIPESTATUS[0]}

# test-qemu: ~75 s on this machine (50 s of it test_mekf), deterministic (-icount): in make test
TEST_EXTRA += cross check-symbols test-qemu float-vs-double ownmath-vs-libm
TEST_LOGS += $(CROSS_DIR)/check-symbols.log $(CROSS_DIR)/check-fixed-symbols.log $(QEMU_DIR)/test-qemu.log \
             build/float-vs-double.log build/ownmath-vs-libm.log
-include $(wildcard $(CROSS_DIR)/*/*.d)

# ---- emulated runs: make test-qemu ---------------------------------------------------------
# Bare-metal images of a subset of the unit tests for QEMU's mps2-an386 (Cortex-M4F, hard
# float) and mps2-an385 (Cortex-M3, no FPU: soft-float build), newlib + semihosting
# (rdimon.specs) for printf and the exit code, test/qemu/startup.c + mps2.ld; then the
# instruction counts per update of every filter whose header exists (test/qemu/bench.c,
# -O2 on Cortex-M4F, samples generated into build/qemu from $OM_SHARED when present).
# QEMU_OWNMATH=1: the same with the library's own float kernels (-DOM_OWN_FLOAT_MATH=1), in
# build/qemu-ownmath
QEMU_DIR := build/qemu$(if $(QEMU_OWNMATH),-ownmath)
QEMU_TESTS := $(wildcard test/unit/test_math.c test/unit/test_cgo.c test/unit/test_fix*.c test/unit/test_mekf.c \
                         test/unit/test_cgo_q31.c test/unit/test_calib_q31.c)
QEMU_CF := -std=c99 -O2 -g -Ilib/include -Ihost -Itest -Itest/qemu -I$(QEMU_DIR) -DOM_BARE_METAL=1 \
           -ffunction-sections -fdata-sections -Wall -Wextra $(if $(QEMU_OWNMATH),-DOM_OWN_FLOAT_MATH=1)
QEMU_FLAGS_an386 := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffp-contract=fast
QEMU_FLAGS_an385 := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft
QEMU_LD := --specs=rdimon.specs -T test/qemu/mps2.ld -Wl,--gc-sections
QEMU_BENCH_N ?= 3000
QEMU_BENCH_FILTERS := $(foreach f,cgo cgo_q31 mekf usque request pf maglag,$(if $(wildcard lib/include/openmotion/om_$(f).h),$(f)))
QEMU_BENCH_DEFS := $(foreach f,$(QEMU_BENCH_FILTERS),-DOM_BENCH_$(shell echo $(f) | tr a-z A-Z)=1) -DOM_BENCH_N=$(QEMU_BENCH_N)

$(QEMU_DIR)/%/obj/lib.stamp: $(LIB_SRC) $(wildcard lib/include/openmotion/*.h) tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	@rm -f $(dir $@)*.o $(QEMU_DIR)/$*/libom.a
	cd $(dir $@) && $(ARM_CC) $(QEMU_FLAGS_$*) $(patsubst -I%,-I$(CURDIR)/%,$(QEMU_CF)) -c $(addprefix $(CURDIR)/,$(LIB_SRC))
	arm-none-eabi-ar rcs $(QEMU_DIR)/$*/libom.a $(dir $@)*.o
	@touch $@

$(QEMU_DIR)/an386/%.elf: test/unit/%.c $(QEMU_DIR)/an386/obj/lib.stamp test/qemu/startup.c test/qemu/mps2.ld
	$(ARM_CC) $(QEMU_FLAGS_an386) $(QEMU_CF) $< test/qemu/startup.c $(QEMU_DIR)/an386/libom.a $(QEMU_LD) -lm -o $@
$(QEMU_DIR)/an385/%.elf: test/unit/%.c $(QEMU_DIR)/an385/obj/lib.stamp test/qemu/startup.c test/qemu/mps2.ld
	$(ARM_CC) $(QEMU_FLAGS_an385) $(QEMU_CF) $< test/qemu/startup.c $(QEMU_DIR)/an385/libom.a $(QEMU_LD) -lm -o $@

$(QEMU_DIR)/bench_samples.c: test/qemu/gen_samples.py
	@mkdir -p $(dir $@)
	OM_SHARED=$${OM_SHARED:-$(CURDIR)/../shared} python3 test/qemu/gen_samples.py $@ $(QEMU_BENCH_N)
# the benchmark image's compile + link line but its samples and filter defines (shared by
# test-qemu's bench.elf, qemu-trials and qemu-profile)
QEMU_BENCH_BUILD = $(QEMU_FLAGS_an386) $(QEMU_CF) test/qemu/bench.c test/qemu/startup.c \
  $(QEMU_DIR)/an386/libom.a $(QEMU_LD) -lm
$(QEMU_DIR)/bench.elf: test/qemu/bench.c $(QEMU_DIR)/bench_samples.c $(QEMU_DIR)/an386/obj/lib.stamp test/qemu/startup.c
	$(ARM_CC) $(QEMU_BENCH_BUILD) $(QEMU_BENCH_DEFS) $(QEMU_DIR)/bench_samples.c -o $@

# make qemu-trials: the same benchmark on 3000 samples of every shared BROAD trial (the counts
# depend on the data), a table and the largest count per filter; ~20 s, not part of make test
.PHONY: qemu-trials
qemu-trials: $(QEMU_DIR)/an386/obj/lib.stamp test/qemu/bench.c test/qemu/gen_samples.py test/qemu/startup.c
	ARM_CC="$(ARM_CC)" OUT=$(QEMU_DIR)/trials \
	  QEMU_BENCH_FLAGS="$(QEMU_BENCH_BUILD) $(QEMU_BENCH_DEFS)" \
	  tools/qemu_trials.sh

# make qemu-profile FILTER=mekf: that filter's instructions per update by function on the
# emulated Cortex-M4F (a single-step trace of the benchmark, streamed, never stored); not in
# make test. QEMU_PROFILE_N=600 samples (the trace is ~10^3 lines per update: pf takes minutes)
.PHONY: qemu-profile
qemu-profile: $(QEMU_DIR)/an386/obj/lib.stamp test/qemu/bench.c test/qemu/gen_samples.py test/qemu/startup.c
	@ARM_CC="$(ARM_CC)" OUT=$(QEMU_DIR)/profile \
	  QEMU_PROFILE_FLAGS="$(QEMU_BENCH_BUILD)" \
	  tools/qemu_profile.sh $(or $(FILTER),$(error make qemu-profile needs FILTER=cgo|cgo-q|mekf|usque|request|pf|maglag))

# test_mekf takes ~50 s emulated on the M4F and > 5 min on the soft-float M3 (it does not
# shorten its loops under OM_TEST_QUICK): the M3 run of it only with `make test-qemu QEMU_FULL=1`.
QEMU_SLOW_an385 := $(if $(QEMU_FULL),,test_mekf)
QEMU_T386 := $(QEMU_TESTS:test/unit/%.c=%)
QEMU_T385 := $(filter-out $(QEMU_SLOW_an385),$(QEMU_TESTS:test/unit/%.c=%))
QEMU_ELF := $(QEMU_T386:%=$(QEMU_DIR)/an386/%.elf) $(QEMU_T385:%=$(QEMU_DIR)/an385/%.elf)
test-qemu: $(QEMU_ELF) $(QEMU_DIR)/bench.elf
	@$(if $(QEMU_SLOW_an385),echo "test-qemu: not run on mps2-an385 (soft float, too slow emulated): $(QEMU_SLOW_an385); QEMU_FULL=1 runs it";) \
	 QEMU_TIMEOUT=$(if $(QEMU_FULL),900,150) test/qemu/run.sh $(QEMU_T386:%=mps2-an386:$(QEMU_DIR)/an386/%.elf) \
	  $(QEMU_T385:%=mps2-an385:$(QEMU_DIR)/an385/%.elf) mps2-an386:$(QEMU_DIR)/bench.elf | tee $(QEMU_DIR)/test-qemu.log; \
	 exit $${PIPESTATUS[0]}
