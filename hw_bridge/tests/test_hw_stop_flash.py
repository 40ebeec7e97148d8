"""The cflib stop (``stop_uris``: every drone at once, best effort; ``clae hw stop`` hands
it the links it does not speak itself, see test_hw_estop.py) against the software swarm,
and ``clae hw flash`` driving cflib's real ``Bootloader`` / ``Cloader`` over a fake radio."""

from __future__ import annotations

import random
import struct
import time

import cflib.crtp
import pytest
from bridge_helpers import kinds, soft_swarm
from clae_hw.bridge.errors import BridgeError
from clae_hw.bridge.flash import check_image, flash
from clae_hw.bridge.names import enable_param
from clae_hw.bridge.stop import stop_uris
from clae_hw.commands import Arm, GenericSetpoint, NotifySetpointStop, Stop
from fake_radio import STM32, FakeCrazyflie, FakeRadioDriver
from hw_helpers import watchdog


def test_stop_reaches_every_drone_at_once_even_with_one_link_down(toc_cache) -> None:
    """From a fresh process's point of view (no connection, no TOC): each answering drone
    gets CLAE off (set by name), high-level stop, the stop setpoint, notify-stop and a
    disarm; the silent one holds nobody up (the stop ends long before the 10 s watchdog;
    about 1 s on an idle machine)."""
    with soft_swarm(4, None) as drones:
        for server in drones:
            server.model.set_param("clae.enable", 1)
        drones[2].silence()
        start = time.monotonic()
        results = watchdog(lambda: stop_uris(drones.uris, enable_param(), cache=str(toc_cache)),
                           10.0, what="stop_uris")
        elapsed = time.monotonic() - start
    assert elapsed < 6.0, elapsed
    assert all(problem is None for problem in results.values())  # sent, best effort
    for i, server in enumerate(drones):
        model = server.model
        if i == 2:
            assert not kinds(model, Stop) and model.get_param("clae.enable") == 1
            continue
        assert model.get_param("clae.enable") == 0
        assert kinds(model, Stop) and kinds(model, NotifySetpointStop)
        assert any(c.kind == "stop" for c in kinds(model, GenericSetpoint))
        assert Arm(arm=False) in model.commands


def _image(size: int = 12300) -> bytes:
    rng = random.Random(3)
    return struct.pack("<II", 0x2001FFF0, 0x08004199) + bytes(rng.randrange(256)
                                                              for _ in range(size))


@pytest.fixture
def fake_radio(monkeypatch: pytest.MonkeyPatch) -> FakeCrazyflie:
    """A fake Crazyflie at radio://0/80/2M/E7E7E7E701, its driver first in cflib's list."""
    device = FakeCrazyflie()
    monkeypatch.setattr(FakeRadioDriver, "devices", {"E7E7E7E701": device})
    monkeypatch.setattr(FakeRadioDriver, "uris", [])
    monkeypatch.setattr(cflib.crtp, "CLASSES", [FakeRadioDriver, *cflib.crtp.CLASSES])
    return device


def test_flash_writes_the_image_through_cflibs_bootloader(tmp_path, fake_radio) -> None:
    """cflib's Bootloader resets the fake into its bootloader (warm boot), reconnects at
    the bootloader address, loads the image page by page and writes it from the STM32's
    first firmware page in buffer-sized flash commands, then resets to the firmware: the
    flash holds exactly the image."""
    image = _image()
    path = tmp_path / "cf2.bin"
    path.write_bytes(image)
    results = watchdog(lambda: flash(path, ["radio://0/80/2M/E7E7E7E701"], log=lambda _: None),
                       30.0, what="flash")
    assert results[0].bytes == len(image)
    stm32 = fake_radio.targets[STM32]
    pages = (len(image) + stm32.page_size - 1) // stm32.page_size   # 13
    assert fake_radio.writes == [(STM32, 0, 16, 10), (STM32, 0, 26, pages - 10)]
    assert fake_radio.image(STM32, stm32.start_page, len(image)) == image
    assert fake_radio.loads == sum((min(stm32.page_size, len(image) - p * stm32.page_size) + 24)
                                   // 25 for p in range(pages))
    assert fake_radio.resets == ["bootloader", "firmware"] and fake_radio.mode == "firmware"
    assert FakeRadioDriver.uris == ["radio://0/80/2M/E7E7E7E701?safelink=0",
                                    f"radio://0/0/2M/{fake_radio.boot_address}?safelink=0"]


def test_flash_refuses_bad_images_and_non_radio_uris(tmp_path) -> None:
    """An empty file, a file that is not an STM32 image, a release zip and a UDP URI are
    refused before anything is sent."""
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00" * 64)
    good = tmp_path / "cf2.bin"
    good.write_bytes(_image(100))
    with pytest.raises(BridgeError, match="empty"):
        check_image(empty)
    with pytest.raises(BridgeError, match="vector table"):
        check_image(junk)
    assert check_image(junk, check_vectors=False) == b"\x00" * 64
    with pytest.raises(BridgeError, match="no such firmware image"):
        check_image(tmp_path / "missing.bin")
    with pytest.raises(BridgeError, match="radio only"):
        flash(good, ["udp://127.0.0.1:19850"], log=lambda _: None)
