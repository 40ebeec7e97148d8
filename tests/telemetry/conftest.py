import pytest

from clae_sdk.telemetry import listening_endpoints, loopback_options


@pytest.fixture
def listener():
    """A zenoh peer session listening on a free loopback port (scouting off) + its endpoint."""
    session = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    yield session, listening_endpoints(session)[0]
    session.close()


@pytest.fixture
def pair(listener):
    """Two linked peer sessions: (listening, connecting)."""
    a, endpoint = listener
    b = loopback_options(connect=[endpoint]).open()
    yield a, b
    b.close()
