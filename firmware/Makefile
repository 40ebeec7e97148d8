# CLAE onboard core: host library (tests), Cortex-M4 objects (size) and the QEMU benchmark.
#
#   make host   WEIGHTS=DIR [BUILD=DIR]  core + host entry points -> BUILD/libclae_host.so
#   make target WEIGHTS=DIR [BUILD=DIR]  core + app against stubs/ with the Crazyflie flags
#   make bench  WEIGHTS=DIR BENCH_INPUTS=DIR [BUILD=DIR]  Cortex-M4 ELF for qemu-system-arm
#   make headers-check WEIGHTS=DIR CRAZYFLIE_BASE=DIR  the app against the real firmware headers
#   make cf2 CRAZYFLIE_BASE=DIR [WEIGHTS=DIR]  the real firmware: the out-of-tree app built
#        and linked into crazyflie-firmware -> app/build/cf2.bin (WEIGHTS: app/weights)
#
# WEIGHTS is the directory `clae export firmware --out` wrote (it holds clae_weights.h).
# Every path here derives from this Makefile's directory, so `make -C firmware ...` works
# from any directory; relative WEIGHTS / CRAZYFLIE_BASE are taken from firmware/.

BUILD ?= build
WEIGHTS ?= $(BUILD)/weights
BENCH_INPUTS ?= $(BUILD)/bench
HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))

CORE_SRC := $(wildcard $(HERE)core/*.c)
CORE_HDR := $(wildcard $(HERE)core/*.h)
APP_SRC := $(wildcard $(HERE)app/src/*.c)
WARN := -Wall -Wextra -Werror -Wdouble-promotion -Wshadow

CC ?= gcc
HOST_CFLAGS := -std=c99 -pedantic -O2 -fPIC $(WARN)

ARM_CC := arm-none-eabi-gcc
ARM_SIZE := arm-none-eabi-size
ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
ARM_CFLAGS := $(ARCH) -Os -g3 -fno-math-errno -mfp16-format=ieee -DARM_MATH_CM4 \
  -D__FPU_PRESENT=1 -DSTM32F4XX -DSTM32F40_41xxx -DHSE_VALUE=8000000 \
  -ffunction-sections -fdata-sections $(WARN)

.PHONY: host target bench headers-check cf2 clean

host: $(BUILD)/libclae_host.so

$(BUILD)/libclae_host.so: $(CORE_SRC) $(CORE_HDR) $(HERE)host/clae_host.c $(WEIGHTS)/clae_weights.h
	@mkdir -p $(BUILD)
	$(CC) $(HOST_CFLAGS) -shared -I$(HERE)core -I$(WEIGHTS) $(CORE_SRC) $(HERE)host/clae_host.c \
	  -o $@ -lm

ARM_CORE_OBJ := $(patsubst $(HERE)core/%.c,$(BUILD)/arm/core/%.o,$(CORE_SRC))
ARM_APP_OBJ := $(patsubst $(HERE)app/src/%.c,$(BUILD)/arm/app/%.o,$(APP_SRC))

target: $(ARM_CORE_OBJ) $(ARM_APP_OBJ)
	@echo "core (firmware/core):"
	@$(ARM_SIZE) -t $(ARM_CORE_OBJ)
	@echo "app (firmware/app/src, without clae_core_unity.o: the core again):"
	@$(ARM_SIZE) -t $(filter-out %/clae_core_unity.o,$(ARM_APP_OBJ))

$(BUILD)/arm/core/%.o: $(HERE)core/%.c $(CORE_HDR) $(WEIGHTS)/clae_weights.h
	@mkdir -p $(dir $@)
	@echo "  ARM CC  core/$(notdir $<)"
	@$(ARM_CC) -std=c99 -pedantic $(ARM_CFLAGS) -fstack-usage -I$(HERE)core -I$(WEIGHTS) -c $< -o $@

# the app as the firmware builds it (gnu11), against stub headers of the firmware API
$(BUILD)/arm/app/%.o: $(HERE)app/src/%.c $(wildcard $(HERE)app/src/*.h) $(CORE_HDR) $(wildcard $(HERE)stubs/*.h)
	@mkdir -p $(dir $@)
	@echo "  ARM CC  app/src/$(notdir $<)"
	@$(ARM_CC) -std=gnu11 $(ARM_CFLAGS) -fstack-usage -I$(HERE)stubs -I$(HERE)core -I$(WEIGHTS) \
	  -c $< -o $@

BENCH_SRC := $(HERE)bench/bench_main.c $(HERE)bench/startup.c $(HERE)bench/semihost.c

bench: $(BUILD)/clae_bench.elf

$(BUILD)/clae_bench.elf: $(ARM_CORE_OBJ) $(BENCH_SRC) $(HERE)bench/bench.ld $(BENCH_INPUTS)/bench_inputs.h
	$(ARM_CC) -std=c99 $(ARM_CFLAGS) -I$(HERE)core -I$(HERE)bench -I$(BENCH_INPUTS) -I$(WEIGHTS) \
	  $(BENCH_SRC) $(ARM_CORE_OBJ) -T$(HERE)bench/bench.ld -nostartfiles --specs=nano.specs \
	  --specs=nosys.specs -Wl,--gc-sections -Wl,-Map=$(BUILD)/clae_bench.map -lm -o $@
	$(ARM_SIZE) $@

# A compile check (no link) of the app against a crazyflie-firmware checkout's own headers
# and FreeRTOS (vendor/FreeRTOS submodule); the real build is firmware/app's Makefile.
CF_INCLUDES := vendor/FreeRTOS/include vendor/FreeRTOS/portable/GCC/ARM_CM4F src/config \
  src/platform/interface src/deck/interface src/deck/drivers/interface src/drivers/interface \
  src/drivers/bosch/interface src/drivers/esp32/interface src/hal/interface \
  src/modules/interface src/modules/interface/kalman_core src/modules/interface/lighthouse \
  src/modules/interface/outlierfilter src/modules/interface/cpx src/modules/interface/p2pDTR \
  src/modules/interface/controller src/modules/interface/estimator src/utils/interface \
  src/utils/interface/kve src/utils/interface/lighthouse src/utils/interface/tdoa

headers-check:
	@test -f $(CRAZYFLIE_BASE)/src/modules/interface/controller/controller.h || \
	  (echo "CRAZYFLIE_BASE=$(CRAZYFLIE_BASE) is not a crazyflie-firmware checkout"; exit 1)
	@mkdir -p $(BUILD)/headers-check && touch $(BUILD)/headers-check/autoconf.h
	@for f in $(APP_SRC); do echo "  CHECK   $$f"; \
	  $(ARM_CC) -std=gnu11 $(ARM_CFLAGS) -DUSE_STDPERIPH_DRIVER -DCRAZYFLIE_FW -D__firmware__ \
	    -DCONFIG_CONTROLLER_OOT=1 -DCONFIG_APP_ENABLE=1 -Wmissing-braces \
	    -I$(BUILD)/headers-check $(addprefix -I$(CRAZYFLIE_BASE)/,$(CF_INCLUDES)) \
	    -I$(HERE)core -I$(WEIGHTS) -fsyntax-only $$f || exit 1; done

# The real build (app/Makefile, the firmware's tools/make/oot.mk): cf2_defconfig, app-config
# merged, the whole firmware with the app compiled and linked under the firmware's flags.
CF2_WEIGHTS := $(if $(filter command line environment override,$(origin WEIGHTS)),$(WEIGHTS),$(HERE)app/weights)

cf2:
	@test -n "$(CRAZYFLIE_BASE)" || \
	  (echo "make cf2: set CRAZYFLIE_BASE=/path/to/crazyflie-firmware (a checkout with its submodules; firmware/README.md)"; exit 1)
	@test -f $(abspath $(CRAZYFLIE_BASE))/tools/make/oot.mk || \
	  (echo "make cf2: CRAZYFLIE_BASE=$(abspath $(CRAZYFLIE_BASE)) is not a crazyflie-firmware checkout (no tools/make/oot.mk)"; exit 1)
	@test -f $(abspath $(CF2_WEIGHTS))/clae_weights.h || \
	  (echo "make cf2: $(abspath $(CF2_WEIGHTS))/clae_weights.h is missing: run \`clae export firmware --bundle RUN_DIR --out DIR\` and pass WEIGHTS=DIR"; exit 1)
	$(MAKE) -C $(HERE)app cf2 CRAZYFLIE_BASE=$(abspath $(CRAZYFLIE_BASE)) CLAE_WEIGHTS=$(abspath $(CF2_WEIGHTS))

clean:
	rm -rf $(BUILD)
