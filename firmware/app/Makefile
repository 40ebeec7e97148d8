# CLAE steering app for the Crazyflie 2.1: an out-of-tree (OOT) app of crazyflie-firmware.
#
#   clae export firmware --bundle RUN_DIR --out weights           # writes weights/clae_weights.h
#   make -C firmware cf2 CRAZYFLIE_BASE=/path/to/crazyflie-firmware [WEIGHTS=DIR]
#                                        # from anywhere: firmware/app/build/cf2.bin
#   make CRAZYFLIE_BASE=/path/to/crazyflie-firmware cf2            # the same, from firmware/app
#   make CRAZYFLIE_BASE=/path/to/crazyflie-firmware cload          # flash over the radio
#
# CRAZYFLIE_BASE is a full firmware checkout with its submodules (vendor/FreeRTOS,
# vendor/CMSIS, vendor/libdw1000). CLAE_WEIGHTS is the directory holding the generated
# clae_weights.h (default: firmware/app/weights). Relative paths are taken from the
# directory make runs in (firmware/app); every path below is absolute and derived from this
# Makefile's own location, never from $(PWD), so `make -C` works from any directory.
#
# `cf2` runs the firmware's own steps: `cf2_defconfig` (only while build/.config does not
# exist yet), then oot.mk's `all`, which merges app-config into build/.config and builds.

APP_DIR := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))

CRAZYFLIE_BASE ?= $(APP_DIR)/../../../crazyflie-firmware
CLAE_WEIGHTS ?= $(APP_DIR)/weights
override CRAZYFLIE_BASE := $(abspath $(CRAZYFLIE_BASE))
override CLAE_WEIGHTS := $(abspath $(CLAE_WEIGHTS))
CLAE_CORE := $(abspath $(APP_DIR)/../core)

# oot.mk's defaults are $(PWD) based; these are not
OOT := $(APP_DIR)
OOT_CONFIG := $(APP_DIR)/app-config
# src/Kbuild adds these to the app's own objects (ccflags-y), not to the whole firmware as
# EXTRA_CFLAGS would: another weights directory recompiles the app only
export CLAE_CORE CLAE_WEIGHTS

ifeq ($(filter clean,$(MAKECMDGOALS)),)
ifeq ($(wildcard $(CRAZYFLIE_BASE)/tools/make/oot.mk),)
$(error CRAZYFLIE_BASE=$(CRAZYFLIE_BASE) is not a crazyflie-firmware checkout (no tools/make/oot.mk); see firmware/README.md, "On the Crazyflie")
endif
ifeq ($(wildcard $(CRAZYFLIE_BASE)/vendor/FreeRTOS/include/FreeRTOS.h),)
$(error CRAZYFLIE_BASE=$(CRAZYFLIE_BASE) has no submodules (vendor/FreeRTOS is empty): run `git submodule update --init` there; see firmware/README.md)
endif
ifeq ($(wildcard $(CRAZYFLIE_BASE)/vendor/CMSIS/CMSIS/Core/Include),)
$(error CRAZYFLIE_BASE=$(CRAZYFLIE_BASE) has no submodules (vendor/CMSIS is empty): run `git submodule update --init` there; see firmware/README.md)
endif
ifeq ($(wildcard $(CLAE_WEIGHTS)/clae_weights.h),)
$(error $(CLAE_WEIGHTS)/clae_weights.h is missing: run `clae export firmware --bundle RUN_DIR --out $(CLAE_WEIGHTS)` (or pass WEIGHTS=DIR to make -C firmware cf2))
endif
endif

include $(CRAZYFLIE_BASE)/tools/make/oot.mk

.PHONY: cf2

cf2:
	@if [ ! -f $(OOT)/build/.config ]; then $(MAKE) -f $(APP_DIR)/Makefile cf2_defconfig; fi
	$(MAKE) -f $(APP_DIR)/Makefile all
