# embedded.mk - cross builds of lib/ for three MCU classes, the symbol checks on their
# objects, the footprint report (make size) and the emulated runs (make test-qemu).
#
#   cortex-m4f     arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
#   cortex-m0plus  arm-none-eabi-gcc -mcpu=cortex-m0plus -mthumb (no FPU: float is soft-float)
#   rv32imac       riscv64-unknown-elf-gcc -march=rv32imac -mabi=ilp32 -ffreestanding: this
#                  toolchain has no libc and no libm, so only the modules that do not include
#                  <math.h> (directly or through om_math.h) are built there: the fixed-point
#                  path (om_fix, om_cgo_q31, om_calib_q31) and anything else libm-free.
# All at -Os with the project's warnings (-Werror), -ffunction-sections -fdata-sections,
# -fstack-usage and -fcallgraph-info=su (read by tools/stack.py).
ARM_CC := arm-none-eabi-gcc
RV_CC := riscv64-unknown-elf-gcc
CROSS_WARN := $(WARN_C)
CROSS_COMMON := -Os -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su -Ilib/include -MMD -MP
CROSS_M4F := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CROSS_M0P := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
CROSS_RV := -march=rv32imac -mabi=ilp32 -ffreestanding
CROSS_DIR := build/cross

# fixed-point path: must not contain soft-float calls nor libm/libc (checked on every target)
FIX_SRC := $(filter lib/src/om_fix.c lib/src/%_q31.c,$(LIB_SRC))

M4F_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f/%.o)
M0P_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m0plus/%.o)
# rv32: the libm-free sources: those whose include closure (host gcc -M) has no math.h;
# computed only when a cross goal runs
ifneq ($(filter cross size test check-symbols test-qemu,$(MAKECMDGOALS)),)
RV_SRC := $(shell for f in $(LIB_SRC); do gcc -M -Ilib/include $$f 2>/dev/null | grep -q '/math\.h' || echo $$f; done)
endif
RV_OBJ := $(RV_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o)
FIX_OBJ_ALL := $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f/%.o) $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m0plus/%.o) \
               $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o)

$(CROSS_DIR)/cortex-m4f/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CROSS_WARN) $(CROSS_M4F) $(CROSS_COMMON) -c $< -o $@
$(CROSS_DIR)/cortex-m0plus/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CROSS_WARN) $(CROSS_M0P) $(CROSS_COMMON) -c $< -o $@
$(CROSS_DIR)/rv32imac/%.o: lib/src/%.c tools/mk/embedded.mk
	@mkdir -p $(dir $@)
	$(RV_CC) $(CROSS_WARN) $(CROSS_RV) $(CROSS_COMMON) -c $< -o $@

RV_LIB_OBJ := $(sort $(RV_OBJ) $(FIX_SRC:lib/src/%.c=$(CROSS_DIR)/rv32imac/%.o))
$(CROSS_DIR)/cortex-m4f/libopenmotion.a: $(M4F_OBJ)
	@rm -f $@ && arm-none-eabi-ar rcs $@ $^
$(CROSS_DIR)/cortex-m0plus/libopenmotion.a: $(M0P_OBJ)
	@rm -f $@ && arm-none-eabi-ar rcs $@ $^
$(CROSS_DIR)/rv32imac/libopenmotion.a: $(RV_LIB_OBJ)
	@rm -f $@ && riscv64-unknown-elf-ar rcs $@ $^

.PHONY: cross size check-symbols check-fixed-symbols test-qemu
cross: $(CROSS_DIR)/cortex-m4f/libopenmotion.a $(CROSS_DIR)/cortex-m0plus/libopenmotion.a $(CROSS_DIR)/rv32imac/libopenmotion.a
	@echo "cross: cortex-m4f $(words $(M4F_OBJ)), cortex-m0plus $(words $(M0P_OBJ)), rv32imac $(words $(RV_LIB_OBJ)) objects, warning-free"
	@echo "cross: rv32imac (no libc/libm) leaves out: $(notdir $(filter-out $(RV_SRC) $(FIX_SRC),$(LIB_SRC)))"

# No heap and no double-precision math in any library object (M4F: double becomes __aeabi_d*);
# the fixed-point objects additionally call nothing but the library itself and libgcc's
# integer helpers, on all three targets (no soft-float, no libm, no libc).
check-symbols: cross
	@tools/check_symbols.sh $(M4F_OBJ)
	@tools/check_symbols.sh --fixed $(FIX_OBJ_ALL)

# footprint: readable table + build/size.tsv (see tools/size.py for the method)
size: cross
	@python3 tools/size.py --out build/size.tsv \
	  --target cortex-m4f "$(ARM_CC) $(CROSS_M4F)" $(CROSS_DIR)/cortex-m4f \
	  --target cortex-m0plus "$(ARM_CC) $(CROSS_M0P)" $(CROSS_DIR)/cortex-m0plus \
	  --target rv32imac "$(RV_CC) $(CROSS_RV)" $(CROSS_DIR)/rv32imac

TEST_EXTRA += cross check-symbols
-include $(wildcard $(CROSS_DIR)/*/*.d)
