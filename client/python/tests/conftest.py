import pathlib
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # chute_client
sys.path.insert(0, str(HERE))         # daemon

from daemon import Daemon  # noqa: E402


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(tmp_path_factory.mktemp("chuted") / "data").start()
    yield d
    d.stop()


@pytest.fixture
def client(daemon):
    from chute_client import Client
    return Client(daemon.url, timeout=30)
