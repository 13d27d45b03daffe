"""Zenoh's own log, read back into this process's log: what the router refused, in one line each.

Zenoh writes its log to standard output. ``ZenohLog.start`` puts a pipe there (this process's Python
output keeps the real one) and a thread reads it into the log (standard error): a message the access control refused becomes
``refused: sge-planner may not put on sge/robot/nav/goal`` (the 1st, 10th, 100th... time for a sender,
action and key), a TLS session refused for its certificate becomes ``refused a TLS session: ...``;
other lines of WARN and above pass unchanged. Zenoh logs every access decision at TRACE, so this needs
that level for the access-control target only; its permission cache is filled for every action when a
key is first declared, and those lines are not refusals of anything sent.
"""

from __future__ import annotations

import logging
import os
import re
import sys
import threading
from collections import Counter

from sge.bus.base import worth_logging

log = logging.getLogger("sge.router")

ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_CACHING = re.compile(r"caching permissions for `(?P<key>[^`]*)`")
_DECIDED = re.compile(r"(?P<zid>[0-9a-f]+) on (?P<subject>\S+) is (?P<verdict>un)?authorized to "
                      r"(?P<action>.+?) \((?P<flow>ingress|egress)\) on (?P<key>\S+)")
_CACHED = re.compile(r"Using cached result: (?P<zid>[0-9a-f]+) is unauthorized to "
                     r"(?P<action>.+?) \((?P<flow>ingress|egress)\) on (?P<key>\S+)")
_COMMON_NAME = re.compile(r"CertCommonName\(([^)]*)\)")
_TLS = re.compile(r"zenoh_link_tls::unicast: (?P<reason>.*?)(?:\. Hint: .*)?$")


class ZenohLog:
    def __init__(self) -> None:
        self.refused: Counter[tuple[str, str, str]] = Counter()  # (sender, action, key)
        self.refused_sessions: Counter[str] = Counter()  # reason
        self._names: dict[str, str] = {}  # zid -> certificate common name
        self._caching: dict[str, str] = {}  # thread -> the key whose permissions it is caching

    def start(self, access_control: bool) -> None:
        """From now on zenoh's log comes here; call before the first Zenoh session is opened."""
        from sge.bus.session import start_zenoh_log  # here: reading the log needs no transport

        read_end, write_end = os.pipe()
        sys.stdout.flush()
        sys.stdout = os.fdopen(os.dup(1), "w", buffering=1)
        os.dup2(write_end, 1)
        os.close(write_end)
        threading.Thread(target=self._read, args=(read_end,), name="zenoh-log", daemon=True).start()
        start_zenoh_log(f"warn,{ACL_TARGET}=trace" if access_control else "warn")

    def _read(self, fd: int) -> None:
        with os.fdopen(fd, errors="replace") as lines:
            for line in lines:
                self.line(_ANSI.sub("", line.rstrip("\n")))

    def line(self, line: str) -> None:
        if ACL_TARGET in line:
            self._access(line)
        elif (m := _TLS.search(line)) and "handshake eof" in m["reason"]:
            log.debug("a TCP connection closed before its TLS handshake (a readiness probe?)")
        elif m:
            reason = m["reason"]
            self.refused_sessions[reason] += 1
            if worth_logging(self.refused_sessions[reason]):
                log.warning("refused a TLS session: %s (%d so far)", reason, self.refused_sessions[reason])
        elif line.strip():
            print(line, file=sys.stderr)

    def _access(self, line: str) -> None:
        thread = m[1] if (m := _THREAD.search(line)) else ""
        if m := _CACHING.search(line):
            self._caching[thread] = m["key"]
            return
        if m := _DECIDED.search(line):
            if name := _COMMON_NAME.search(m["subject"]):
                self._names[m["zid"]] = name[1]
            if self._caching.get(thread) == m["key"] or not m["verdict"]:
                return  # the cache being filled, or allowed
        else:
            self._caching.pop(thread, None)
            if not (m := _CACHED.search(line)):
                return
        self._refuse(m["zid"], m["action"], m["flow"], m["key"])

    def _refuse(self, zid: str, action: str, flow: str, key: str) -> None:
        sender = self._names.get(zid, f"zid {zid}")
        count = self.refused[sender, action, key] = self.refused[sender, action, key] + 1
        if worth_logging(count):
            what = action.lower() if flow == "ingress" else f"receive a {action.lower()}"
            log.warning("refused: %s may not %s on %s (%d so far)", sender, what, key, count)

    def summary(self) -> str:
        total = sum(self.refused.values())
        return f"access control refused {total} messages from {len({s for s, _, _ in self.refused})} senders, " \
               f"TLS refused {sum(self.refused_sessions.values())} sessions"
