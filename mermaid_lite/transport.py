"""Zenoh plumbing shared by every process: the session configuration and the key layout.

Every key of a run lives under `mermaid/<run_id>/`, so two runs on one machine never cross.
The world's session is the router of the run (it listens); every other process is a client that
connects to it. `docs/protocol.md` lists every key with its publisher, subscribers and message.
"""

from __future__ import annotations

import json
import re
import socket
from dataclasses import dataclass

import zenoh

from mermaid_lite.config import ConfigError, default_path

ROOT = "mermaid"
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
_RUN_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

ROBOT_NODES = ("localisation", "perception", "navigation", "actuator")


@dataclass(frozen=True)
class RunAddress:
    """Where a run lives: its id (key prefix) and the world's endpoint."""

    run_id: str
    endpoint: str = DEFAULT_ENDPOINT

    def __post_init__(self) -> None:
        if not _RUN_ID.match(self.run_id):
            raise ConfigError(f"run id {self.run_id!r}: use 1-64 letters, digits, '_' or '-'")


@dataclass(frozen=True)
class Keys:
    """Key expressions of one run. Robot keys take the robot's team and id."""

    run_id: str

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.run_id}"

    def run(self, suffix: str) -> str:
        return f"{self.prefix}/{suffix}"

    def robot(self, team: str, robot_id: int | str, suffix: str) -> str:
        return f"{self.prefix}/robot/{team}/{robot_id}/{suffix}"

    def relative(self, key: str) -> str:
        """The part of a key after the run prefix (used to name counters)."""
        return key.removeprefix(self.prefix + "/")

    @property
    def clock(self) -> str:
        return self.run("clock")

    @property
    def end(self) -> str:
        return self.run("end")

    @property
    def truth(self) -> str:
        return self.run("truth")

    @property
    def info(self) -> str:
        return self.run("info")

    def status(self, node_id: str) -> str:
        return self.run(f"status/{node_id}")

    def alive(self, node_id: str) -> str:
        return self.run(f"alive/{node_id}")


def robot_node_id(team: str, robot_id: int, node: str) -> str:
    """Name of one robot process, e.g. 'blue/1/navigation'."""
    return f"{team}/{robot_id}/{node}"


def session_config(
    *, listen: str | None = None, connect: str | None = None, overrides: tuple[str, ...] = ()
) -> zenoh.Config:
    """The shared session config (configs/zenoh.json5) as a router (listen) or client (connect).

    `overrides` are 'KEY:VALUE' strings with a JSON5 value, as in the zenoh examples' --cfg.
    """
    config = zenoh.Config.from_file(str(default_path("zenoh.json5")))
    if listen is not None:
        config.insert_json5("mode", json.dumps("router"))
        config.insert_json5("listen/endpoints", json.dumps([listen]))
    if connect is not None:
        config.insert_json5("connect/endpoints", json.dumps([connect]))
    for item in overrides:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ConfigError(f"--cfg {item!r}: expected KEY:VALUE")
        try:
            config.insert_json5(key, value)
        except zenoh.ZError as err:
            raise ConfigError(f"--cfg {item!r}: {err}") from None
    return config


def free_endpoint(host: str = "127.0.0.1") -> str:
    """A TCP endpoint on a port that is free now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        port = probe.getsockname()[1]
    return f"tcp/{host}:{port}"
