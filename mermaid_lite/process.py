"""Process base: one Zenoh session, validated inputs, counted drops, clean shutdown.

Every mermaid-lite process (world, the four robot processes, the recorder) runs inside a
`Process`. It

- opens the shared session config and closes it on exit (Zenoh callback threads would
  otherwise keep the interpreter alive),
- declares a liveliness token `alive/<node_id>` once it is ready, so others can wait for it,
- feeds every subscription into one queue, in arrival order, from the network thread
  (no extra Python threads); `poll` decodes and validates; an invalid payload is dropped,
  counted per key and logged once per key, never raised,
- stops on SIGINT/SIGTERM and when its parent process dies.
"""

from __future__ import annotations

import ctypes
import os
import queue
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass
from types import FrameType
from typing import Any, Generic, TypeVar

import msgspec
import zenoh

from mermaid_lite import messages
from mermaid_lite.messages import InvalidMessage, Status
from mermaid_lite.transport import Keys, RunAddress, session_config

M = TypeVar("M", bound=msgspec.Struct)

_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Received(Generic[M]):
    key: str
    message: M


def die_with_parent() -> None:
    """Ask Linux to send SIGTERM when the parent process dies (no orphans)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the getppid() check still catches it
        pass


def log(node_id: str, text: str) -> None:
    print(f"[{node_id}] {text}", file=sys.stderr, flush=True)


class Process:
    """A Zenoh participant of one run. Use as a context manager."""

    def __init__(
        self,
        node_id: str,
        address: RunAddress,
        *,
        listen: bool = False,
        cfg: tuple[str, ...] = (),
    ) -> None:
        self.node_id = node_id
        self.keys = Keys(address.run_id)
        self._config = session_config(
            listen=address.endpoint if listen else None,
            connect=None if listen else address.endpoint,
            overrides=cfg,
        )
        self.session: zenoh.Session | None = None
        self._inbox: queue.SimpleQueue[tuple[int, str, bytes]] = queue.SimpleQueue()
        self._kinds: list[type[msgspec.Struct]] = []
        self._subscribers: list[Any] = []
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []
        self.invalid: Counter[str] = Counter()
        self.stopping = False
        self._parent = os.getppid()

    # -- lifecycle ------------------------------------------------------------------------

    def __enter__(self) -> Process:
        die_with_parent()
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._on_signal)
        self.session = zenoh.open(self._config)
        return self

    def announce(self) -> None:
        """Declare `alive/<node_id>`: call once every subscription is in place (ready)."""
        assert self.session is not None
        self._declared.append(self.session.liveliness().declare_token(self.keys.alive(self.node_id)))

    def __exit__(self, *exc: object) -> None:
        for entity in [*self._subscribers, *self._publishers.values(), *self._declared]:
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass
        self._subscribers.clear()
        self._publishers.clear()
        self._declared.clear()
        if self.session is not None:
            self.session.close()
            self.session = None

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.stopping = True

    def should_stop(self) -> bool:
        if os.getppid() != self._parent:
            self.stopping = True
        return self.stopping

    # -- subscriptions ------------------------------------------------------------------------

    def subscribe(self, key_expr: str, kind: type[msgspec.Struct]) -> None:
        """Queue every sample on `key_expr` for `poll`, to be decoded as `kind`."""
        assert self.session is not None
        index = len(self._kinds)
        self._kinds.append(kind)
        inbox = self._inbox

        def deliver(sample: zenoh.Sample) -> None:
            inbox.put((index, str(sample.key_expr), sample.payload.to_bytes()))

        handler = zenoh.handlers.Callback(deliver, indirect=False)
        self._subscribers.append(self.session.declare_subscriber(key_expr, handler))

    def poll(self, timeout: float) -> Received[Any] | None:
        """The next valid message, or None after `timeout` seconds or when stopping."""
        deadline = time.monotonic() + timeout
        while not self.should_stop():
            remaining = deadline - time.monotonic()
            try:
                index, key, payload = self._inbox.get(timeout=max(0.0, min(remaining, 0.2)))
            except queue.Empty:
                if remaining <= 0.0:
                    return None
                continue
            try:
                return Received(key, messages.decode(payload, self._kinds[index]))
            except InvalidMessage as err:
                self.count_invalid(key, str(err))
        return None

    def count_invalid(self, key: str, reason: str) -> None:
        """Drop a message: count it per key, log the first of each key."""
        name = self.keys.relative(key)
        self.invalid[name] += 1
        if self.invalid[name] == 1:
            log(self.node_id, f"dropped invalid message on {name}: {reason} (counting further ones)")

    # -- publishing -----------------------------------------------------------------------

    def publish(self, key: str, message: msgspec.Struct) -> None:
        publisher = self._publishers.get(key)
        if publisher is None:
            assert self.session is not None
            publisher = self.session.declare_publisher(
                key, congestion_control=zenoh.CongestionControl.BLOCK, express=True
            )
            self._publishers[key] = publisher
        publisher.put(messages.encode(message))

    def publish_status(self, t: float, *, final: bool, figures: dict[str, float] | None = None) -> None:
        status = Status(node=self.node_id, t=t, invalid=dict(self.invalid), final=final,
                        figures=figures or {})
        self.publish(self.keys.status(self.node_id), status)

    # -- liveliness and queries -------------------------------------------------------------

    def alive_nodes(self) -> set[str]:
        """Node ids whose liveliness token is currently visible."""
        assert self.session is not None
        prefix = self.keys.alive("")
        replies = self.session.liveliness().get(self.keys.alive("**"), timeout=2.0)
        return {str(reply.ok.key_expr).removeprefix(prefix) for reply in replies if reply.ok}

    def wait_for_nodes(self, expected: set[str], timeout: float) -> set[str]:
        """Wait until every expected node is alive; return the ones still missing."""
        deadline = time.monotonic() + timeout
        missing = set(expected)
        while missing and not self.should_stop() and time.monotonic() < deadline:
            missing = expected - self.alive_nodes()
            if missing:
                time.sleep(0.05)  # polling the liveliness of processes still starting up
        return missing

    def wait_for_departure(self, nodes: set[str], timeout: float) -> None:
        """Wait until none of `nodes` is alive any more (or `timeout`, or a stop request)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not self.should_stop():
            if not nodes & self.alive_nodes():
                return
            time.sleep(0.05)  # polling liveliness while the others shut down

    def query(self, key: str, kind: type[M], timeout: float) -> M | None:
        """Ask a queryable for one message, retrying until it answers validly or time is up."""
        assert self.session is not None
        deadline = time.monotonic() + timeout
        while not self.should_stop() and time.monotonic() < deadline:
            for reply in self.session.get(key, timeout=1.0):
                if reply.ok is None:
                    continue
                try:
                    return messages.decode(reply.ok.payload.to_bytes(), kind)
                except InvalidMessage as err:
                    self.count_invalid(key, str(err))
            time.sleep(0.05)  # the queryable's process is still starting up
        return None

    def serve(self, key: str, message: msgspec.Struct) -> None:
        """Answer every query on `key` with `message`."""
        assert self.session is not None
        payload = messages.encode(message)

        def answer(query: zenoh.Query) -> None:
            with query:
                query.reply(key, payload)

        self._declared.append(self.session.declare_queryable(key, answer))
