"""The viewer tests' browser stand-in: benchmarks/wire.py, the one viser wire client."""

from benchmarks.wire import CAMERA, PROTOCOL, FakeClient, decode, encode, websocket_url

__all__ = ["CAMERA", "PROTOCOL", "FakeClient", "decode", "encode", "websocket_url"]
