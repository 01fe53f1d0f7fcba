"""`pslc lsp` on input that is not a clean LSP stream: one line on standard error saying
why (never a traceback), the next good message still answered, and exit 1 when the
framing itself is broken (a length that is not a length, or too large to be a message)."""

import json
import subprocess
import sys

import pytest

pytest.importorskip("pygls")

CLI = [sys.executable, "-c", "import sys; from pslc.cli import main; sys.exit(main())", "lsp"]


def frame(body: bytes) -> bytes:
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def initialize(rid: int = 1) -> bytes:
    return frame(json.dumps({"jsonrpc": "2.0", "id": rid, "method": "initialize",
                             "params": {"processId": None, "rootUri": None, "capabilities": {}}}).encode())


def serve(data: bytes) -> subprocess.CompletedProcess:
    return subprocess.run(CLI, input=data, capture_output=True, timeout=120)


@pytest.mark.parametrize("header", [b"Content-Length: 99999999999999999999", b"Content-Length: -1",
                                    b"Content-Length: 12abc", "Content-Length: \u0661\u0662".encode()])
def test_a_length_that_is_not_a_message_length_stops_the_server_with_a_reason(header):
    r = serve(header + b"\r\n\r\n{}" + initialize())
    err = r.stderr.decode()
    assert r.returncode == 1, err
    assert "Traceback" not in err and "internal error" not in err
    assert "not a Language Server Protocol stream" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("body", [b"{]}{}", b'{"jsonrpc":"2.0","id":7,"method":"initialize","params":5}',
                                  b'{"jsonrpc":"2.0","id":7,"method":"initialize","params":{}}', b"\xff\xfe", b"[]"])
def test_a_message_that_is_not_json_rpc_is_ignored_in_one_line_and_the_next_answered(body):
    exit_ = frame(b'{"jsonrpc":"2.0","method":"exit"}')
    r = serve(frame(body) + initialize(3) + exit_)
    err = r.stderr.decode()
    assert "Traceback" not in err, err
    assert "(ignored)" in err and all(len(line) < 400 for line in err.splitlines())
    assert b'"id": 3' in r.stdout and b'"capabilities"' in r.stdout  # the good message after it is answered
