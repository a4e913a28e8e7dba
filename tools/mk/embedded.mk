# embedded.mk - cross builds of lib/ for MCUs and the symbol checks on their objects.
ARM_CC := arm-none-eabi-gcc
CROSS_WARN := $(WARN_C)
CROSS_M4F := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os -ffunction-sections -fdata-sections
CROSS_DIR := build/cross

M4F_OBJ := $(LIB_SRC:lib/src/%.c=$(CROSS_DIR)/cortex-m4f/%.o)

$(CROSS_DIR)/cortex-m4f/%.o: lib/src/%.c
	@mkdir -p $(dir $@)
	$(ARM_CC) $(CROSS_WARN) $(CROSS_M4F) -fstack-usage -Ilib/include -c $< -o $@

.PHONY: cross size check-symbols
cross: $(M4F_OBJ)
	@echo "cross: cortex-m4f: $(words $(M4F_OBJ)) objects, warning-free"

# No heap and no double-precision math in the library: read the undefined symbols.
check-symbols: cross
	@tools/check_symbols.sh $(M4F_OBJ)

size: cross
	@arm-none-eabi-size $(M4F_OBJ)

TEST_EXTRA += cross check-symbols
