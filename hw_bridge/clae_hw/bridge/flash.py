"""``clae hw flash IMAGE``: write a built firmware binary to Crazyflies with cflib's
``Bootloader`` (nothing is built here: ``make -C firmware/app ...`` makes ``cf2.bin``).

For each URI in turn: warm boot (the running firmware is reset into the bootloader over
the radio link), ``Bootloader.flash(IMAGE, [Target('cf2', 'stm32', 'fw', [], [])])``, then
the reset back to the firmware. cflib's bootloader speaks only radio URIs. The image is
checked first: a non-empty file, and (unless ``check_vectors=False``) an STM32 vector table
whose first word is a stack pointer in RAM and whose second is a reset handler in flash.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from clae_hw.bridge.errors import BridgeError

STM32_FW = ("cf2", "stm32", "fw", [], [])
RAM = (0x10000000, 0x20030000)      # CCM and SRAM of the STM32F405
FLASH = (0x08000000, 0x08100000)


@dataclass(frozen=True)
class FlashResult:
    """One flashed drone."""

    uri: str
    bytes: int
    seconds: float


def check_image(path: Path, check_vectors: bool = True) -> bytes:
    """The image's bytes, or ``BridgeError`` naming what is wrong with it."""
    if not path.is_file():
        raise BridgeError(f"{path}: no such firmware image")
    data = path.read_bytes()
    if not data:
        raise BridgeError(f"{path}: empty firmware image")
    if path.suffix.lower() == ".zip":
        raise BridgeError(f"{path}: a release .zip; give the STM32 binary (cf2.bin)")
    if check_vectors:
        if len(data) < 8:
            raise BridgeError(f"{path}: {len(data)} bytes, too short for a firmware image")
        sp, reset = struct.unpack("<II", data[:8])
        if not RAM[0] <= sp <= RAM[1] or not FLASH[0] <= (reset & ~1) < FLASH[1]:
            raise BridgeError(f"{path}: does not start with an STM32 vector table (stack "
                              f"0x{sp:08x}, reset 0x{reset:08x}); not a Crazyflie binary? "
                              "(--no-check skips this)")
    return data


def flash(image: Path | str, uris: list[str], *, check_vectors: bool = True,
          progress: Callable[[str, int], None] | None = None,
          log: Callable[[str], None] = print) -> list[FlashResult]:
    """Flash ``image`` to each radio URI in turn (warm boot); ``BridgeError`` naming the
    drone on the first failure."""
    import time

    from cflib.bootloader import Bootloader, Target

    from clae_hw.bridge.link import init_drivers

    path = Path(image)
    data = check_image(path, check_vectors)
    for uri in uris:
        if not uri.startswith("radio://"):
            raise BridgeError(f"{uri}: cflib's bootloader flashes over the radio only "
                              "(radio://...)")
    init_drivers()
    results = []
    for uri in uris:
        start = time.monotonic()
        log(f"{uri}: resetting into the bootloader")
        loader = Bootloader(uri)
        loader.progress_cb = progress
        try:
            if not loader.start_bootloader(warm_boot=True):
                raise BridgeError(f"{uri}: the bootloader did not answer (is the drone on, "
                                  "the URI right?)")
            loader.flash(str(path), [Target(*STM32_FW)])
            if not loader.reset_to_firmware():
                raise BridgeError(f"{uri}: flashed, but the reset to the firmware was not "
                                  "acknowledged: power-cycle it")
        except BridgeError:
            raise
        except Exception as exc:  # cflib raises bare Exceptions
            raise BridgeError(f"{uri}: flashing failed: {exc or type(exc).__name__}") from None
        finally:
            loader.close()
        results.append(FlashResult(uri, len(data), time.monotonic() - start))
        log(f"{uri}: flashed {len(data)} bytes in {results[-1].seconds:.1f} s")
    return results
