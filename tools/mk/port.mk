# port.mk - port layer extras: Cortex-M4F build of port/ and port/mcu/, libFuzzer targets,
# decoder throughput benchmark.

# ---- cross build (hooked into `make cross`) --------------------------------------------------
PORT_CROSS_FLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os -ffunction-sections -fdata-sections
PORT_M4F_SRC := $(wildcard port/*.c port/mcu/*.c)
PORT_M4F_OBJ := $(PORT_M4F_SRC:%.c=build/cross/cortex-m4f-port/%.o)

build/cross/cortex-m4f-port/%.o: %.c
	@mkdir -p $(dir $@)
	arm-none-eabi-gcc $(WARN_C) $(PORT_CROSS_FLAGS) -fstack-usage -Ilib/include -Iport -c $< -o $@

.PHONY: cross-port fuzz fuzz-smoke fuzz-build bench-port
cross-port: $(PORT_M4F_OBJ)
	@tools/check_symbols.sh $(PORT_M4F_OBJ)
	@arm-none-eabi-size $(PORT_M4F_OBJ)
	@echo "cross-port: cortex-m4f: $(words $(PORT_M4F_OBJ)) port objects, warning-free"

cross: cross-port

# ---- fuzzing (clang libFuzzer + ASan + UBSan) ---------------------------------------------------
FUZZ_TARGETS := omb wit csv can gsusb filters filters_double calib log
FUZZ_DIR := build/fuzz
FUZZ_CFLAGS := -std=c99 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
               -Wall -Wextra -Werror -Ilib/include -Iport -Itest/fuzz
FUZZ_PORT_SRC := $(wildcard port/*.c)
FUZZ_BIN := $(FUZZ_TARGETS:%=$(FUZZ_DIR)/fuzz_%)
FUZZ_SECONDS ?= 60
FUZZ_SMOKE_SECONDS ?= 4

$(FUZZ_DIR)/fuzz_%: test/fuzz/fuzz_%.c test/fuzz/fuzz_common.h $(FUZZ_PORT_SRC) $(wildcard port/*.h)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) -o $@ $< $(FUZZ_PORT_SRC) -lm

# the estimators' and the calibration solvers' fuzzers link the library instead of the port layer
$(FUZZ_DIR)/fuzz_filters $(FUZZ_DIR)/fuzz_calib: $(FUZZ_DIR)/fuzz_%: test/fuzz/fuzz_%.c test/fuzz/fuzz_common.h $(LIB_SRC) $(wildcard lib/include/openmotion/*.h)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) -o $@ $< $(LIB_SRC) -lm

# the estimators again in the double build (OM_REAL_DOUBLE: other rounding, other branches)
$(FUZZ_DIR)/fuzz_filters_double: test/fuzz/fuzz_filters.c test/fuzz/fuzz_common.h $(LIB_SRC) $(wildcard lib/include/openmotion/*.h)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) -DOM_REAL_DOUBLE=1 -o $@ $< $(LIB_SRC) -lm

# the CLI's CSV log / estimate readers (C++): the library objects it needs built for the fuzzer
$(FUZZ_DIR)/obj/%.o: lib/src/%.c $(wildcard lib/include/openmotion/*.h)
	@mkdir -p $(dir $@)
	clang -std=c99 -g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -Ilib/include -c $< -o $@
$(FUZZ_DIR)/fuzz_log: test/fuzz/fuzz_log.cpp host/common/log.cpp host/common/log.hpp $(FUZZ_DIR)/obj/om_types.o $(FUZZ_DIR)/obj/om_math.o
	@mkdir -p $(dir $@)
	clang++ -std=c++17 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -Wall -Wextra -Werror \
	  -Ilib/include -Ihost -o $@ test/fuzz/fuzz_log.cpp host/common/log.cpp $(FUZZ_DIR)/obj/om_types.o $(FUZZ_DIR)/obj/om_math.o -lm

fuzz-build: $(FUZZ_BIN)

# `make fuzz`: each target for FUZZ_SECONDS (new inputs kept in build/fuzz/corpus-*, seeds untouched)
fuzz: $(FUZZ_BIN)
	@for t in $(FUZZ_TARGETS); do mkdir -p $(FUZZ_DIR)/corpus-$$t; \
	  echo "== fuzz_$$t ($(FUZZ_SECONDS) s)"; \
	  $(FUZZ_DIR)/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -artifact_prefix=$(FUZZ_DIR)/ \
	    $(FUZZ_DIR)/corpus-$$t test/fuzz/corpus/$${t%_double} || exit 1; done

# `make fuzz-smoke` (in `make test`): a few seconds per target; summary line for sum_tests.sh
fuzz-smoke: $(FUZZ_BIN)
	@p=0; f=0; for t in $(FUZZ_TARGETS); do mkdir -p $(FUZZ_DIR)/corpus-$$t; \
	  if $(FUZZ_DIR)/fuzz_$$t -max_total_time=$(FUZZ_SMOKE_SECONDS) -print_final_stats=1 -artifact_prefix=$(FUZZ_DIR)/ \
	     $(FUZZ_DIR)/corpus-$$t test/fuzz/corpus/$${t%_double} >$(FUZZ_DIR)/smoke-$$t.log 2>&1; then \
	    p=$$((p+1)); echo "fuzz_$$t: ok, $$(grep -o 'stat::number_of_executed_units: *[0-9]*' $(FUZZ_DIR)/smoke-$$t.log | grep -o '[0-9]*$$') runs in $(FUZZ_SMOKE_SECONDS) s"; \
	  else f=$$((f+1)); echo "FAIL fuzz_$$t (see $(FUZZ_DIR)/smoke-$$t.log)"; tail -20 $(FUZZ_DIR)/smoke-$$t.log; fi; done; \
	  echo "fuzz-smoke: $$p passed, $$f failed" | tee $(FUZZ_DIR)/fuzz-smoke.log; [ $$f -eq 0 ]

TEST_EXTRA += fuzz-smoke
TEST_LOGS += $(FUZZ_DIR)/fuzz-smoke.log

# ---- benchmark ------------------------------------------------------------------------------------
build/float/bench_port: test/fuzz/bench_port.c build/float/libomport.a
	$(CC) $(WARN_C) -O2 -Ilib/include -Iport -o $@ $< build/float/libomport.a -lm

bench-port: build/float/bench_port
	@build/float/bench_port

bench: build/float/bench_port
BENCH_EXTRA += build/float/bench_port
