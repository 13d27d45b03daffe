"""The router's reading of Zenoh's log: refusals of what was sent are logged and counted; the access
control's permission cache being filled is not a refusal; TLS refusals are said in one line."""

import logging

from sge.zenoh_log import ACL_TARGET, ZenohLog

ZID = "835e84525fee89da8585f382a5fc87f1"
WHO = f"Interface(lo)+CertCommonName(sge-planner)+Transport(Tls)+{ZID}"


def acl(thread: int, text: str) -> str:
    return f"2026-12-17T21:11:16.760713Z TRACE rx-0 ThreadId({thread:02d}) {ACL_TARGET}: {text}"


def test_the_cache_filled_at_a_declaration_is_not_a_refusal_and_what_is_sent_is(caplog):
    z = ZenohLog()
    with caplog.at_level(logging.WARNING, logger="sge.router"):
        for line in [acl(8, "ACL (ingress): caching permissions for `sge/robot/nav/goal` ..."),
                     acl(8, f"{ZID} on {WHO} is unauthorized to Put (ingress) on sge/robot/nav/goal"),
                     acl(8, f"{ZID} on {WHO} is authorized to Declare/Undeclare Subscriber (ingress) on sge/robot/nav/goal"),
                     acl(8, f"Using cached result: {ZID} is authorized to Declare Subscriber (ingress) on sge/robot/nav/goal")]:
            z.line(line)
        assert not z.refused and not caplog.records
        for _ in range(10):
            z.line(acl(8, f"Using cached result: {ZID} is unauthorized to Put (ingress) on sge/robot/nav/goal"))
        z.line(acl(9, f"{ZID} on {WHO} is unauthorized to Put (ingress) on sge/robot/config/supervisor"))
    assert z.refused == {("sge-planner", "Put", "sge/robot/nav/goal"): 10, ("sge-planner", "Put", "sge/robot/config/supervisor"): 1}
    said = [r.getMessage() for r in caplog.records]
    assert said == ["refused: sge-planner may not put on sge/robot/nav/goal (1 so far)",
                    "refused: sge-planner may not put on sge/robot/nav/goal (10 so far)",
                    "refused: sge-planner may not put on sge/robot/config/supervisor (1 so far)"]
    assert z.summary().startswith("access control refused 11 messages from 1 senders")


def test_tls_refusals_are_one_line_without_zenohs_hint_and_a_probe_is_not_one(caplog, capsys):
    z = ZenohLog()
    with caplog.at_level(logging.INFO, logger="sge.router"):
        z.line("2026-12-17T21:11:47Z  WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: peer sent no certificates. "
               "Hint: increase the system open file limit.")
        z.line("2026-12-17T21:11:47Z  WARN acc-0 ThreadId(05) zenoh_link_tls::unicast: tls handshake eof")
        z.line("2026-12-17T21:11:50Z  WARN ThreadId(01) zenoh::net::runtime::orchestrator: something else")
    assert [r.getMessage() for r in caplog.records] == ["refused a TLS session: peer sent no certificates (1 so far)"]
    assert "something else" in capsys.readouterr().err
