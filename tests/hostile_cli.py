"""A hostile-input pass over every ``pslc`` command (not collected by pytest: run it by hand).

    python tests/hostile_cli.py [--only CMD,...] [--list] [-v]

Every command of ``pslc --help`` is run in-process (``pslc.cli.main``) from a valid base
invocation with one thing changed at a time: each option given bad values (nan, inf,
negative, zero, huge, empty, unicode, wrong types, taken from the option's click type),
each path argument replaced by a bad path (missing, folder, FIFO, device, dangling
symlink, symlink loop, empty, binary, bad UTF-8, under a file, too long, read-only
file system), each input file damaged (truncated, bad UTF-8, NUL bytes, CRLF, lone CR,
BOM, ...). A case fails when the run

- raises out of ``main`` or prints a traceback or "internal error",
- exits with anything but 0, 1 (or 2 for a click usage error, 3 for ``experiment``'s gate),
- succeeds (exit 0) on an input marked bad, or
- loses or empties a user file it was not asked to write.

It prints one line per failure and the counts; exit status 1 when something failed.
The fast regression test is tests/test_fuzz_cli.py.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import os
import shutil
import signal
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIX = ROOT / "tests" / "fixtures"


class Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise Timeout()


@dataclass
class Case:
    cmd: str
    argv: list[str]
    what: str
    bad: bool = False  # exit 0 is a failure
    stdin: str | None = None
    timeout: int = 20
    writes: tuple[str, ...] = ()  # paths the command may change
    ok_codes: tuple[int, ...] = (0, 1)


@dataclass
class Result:
    case: Case
    rc: object
    out: str
    err: str
    problems: list[str] = field(default_factory=list)


def run_main(argv: list[str], stdin: str | None = None, timeout: int = 20) -> tuple[object, str, str]:
    from pslc.cli import main

    out, err = io.StringIO(), io.StringIO()
    old_in = sys.stdin
    sys.stdin = io.StringIO(stdin if stdin is not None else "")
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(list(argv))
    except Timeout:
        rc = "timeout"
    except BaseException as e:  # noqa: BLE001 - whatever escapes main is a finding
        import traceback

        rc = f"escaped {type(e).__name__}: {e}"
        err.write(traceback.format_exc())
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        sys.stdin = old_in
    return rc, out.getvalue(), err.getvalue()


def _digest(root: Path) -> dict[str, tuple[int, str]]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames:
            p = Path(dirpath) / name
            try:
                if p.is_symlink() or not p.is_file():
                    continue
                data = p.read_bytes()
            except OSError:
                continue
            out[str(p)] = (len(data), hashlib.sha1(data).hexdigest())
    return out


def judge(case: Case, rc, out: str, err: str, before: dict, after: dict) -> list[str]:
    text = out + err
    problems = []
    if not isinstance(rc, int):
        problems.append(str(rc))
    elif "internal error" in text or "Traceback (most recent call last)" in text:
        problems.append("internal error")
    elif rc == 2:
        if "Error:" not in err and "PSL" not in err:
            problems.append("exit 2 without a usage error or diagnostic")
    elif rc not in case.ok_codes:
        problems.append(f"exit {rc}")
    elif rc == 0 and case.bad:
        problems.append("silent success on bad input")
    for path, (size, digest) in before.items():
        if any(path == w or path.startswith(w.rstrip("/") + "/") for w in case.writes):
            continue
        now = after.get(path)
        if now is None:
            problems.append(f"user file lost: {path}")
        elif now != (size, digest):
            problems.append(f"user file changed: {path}")
    return problems


# ------------------------------------------------------------------ fixtures ----
def build_fixtures(base: Path) -> dict[str, Path]:
    """Small valid inputs for every command, under ``base``."""
    from pslc.cli import main

    f: dict[str, Path] = {}
    k = base / "knows"
    shutil.copytree(FIX / "data" / "knows", k)
    (k / "knows.schema.toml").write_text(
        '[predicates.KNOWS]\nargs = ["p1", "p2"]\nopen = true\n\n[predicates.LIVED]\nargs = ["p", "place"]\n'
        "open = false\n", encoding="utf-8")
    f["k_psl"], f["k_data"], f["k_config"], f["k_dotdata"] = k / "knows.psl", k / "data", k / "config.json", \
        k / "knows.data"
    f["k_schema"] = k / "knows.schema.toml"
    s = base / "social"
    s.mkdir()
    shutil.copy(ROOT / "rules/examples/social.psl", s)
    shutil.copy(ROOT / "rules/examples/social.schema.toml", s)
    shutil.copytree(FIX / "models" / "social", s / "data")
    f["s_psl"], f["s_data"] = s / "social.psl", s / "data"
    p = base / "paper"
    p.mkdir()
    shutil.copy(ROOT / "rules/street/paper.psl", p)
    text = (ROOT / "rules/street/paper.schema.toml").read_text(encoding="utf-8")
    (p / "paper.schema.toml").write_text('partition_by = "image"\n\n' + text, encoding="utf-8")
    f["p_psl"], f["p_schema"] = p / "paper.psl", p / "paper.schema.toml"
    quiet = lambda argv: run_main(argv, timeout=300)
    rc, _, e = quiet(["example", "-o", str(p / "data"), "--images", "30", "--objects", "4", "-q"])
    assert rc == 0, e
    f["p_data"] = p / "data"
    rc, _, e = quiet(["infer", str(f["k_psl"]), "--data", str(f["k_data"]), "-o", str(base / "k_out"), "-q"])
    assert rc == 0, e
    f["k_out"] = base / "k_out"
    rc, _, e = quiet(["generate", "-n", "2", "--size", "64", "128", "-o", str(base / "scenes"), "-q"])
    assert rc == 0, e
    f["scenes"] = base / "scenes"
    f["image"] = min((base / "scenes" / "rgb").glob("*.png"))
    f["plain"] = base / "plain.txt"
    f["plain"].write_text("just a file\n")
    fifo = base / "fifo"
    os.mkfifo(fifo)
    f["fifo"] = fifo
    (base / "dangling").symlink_to(base / "nowhere")
    f["dangling"] = base / "dangling"
    (base / "loop").symlink_to(base / "loop")
    f["loop"] = base / "loop"
    f["folder"] = base / "emptydir"
    f["folder"].mkdir()
    f["empty"] = base / "empty.txt"
    f["empty"].write_bytes(b"")
    f["binary"] = base / "binary.bin"
    f["binary"].write_bytes(bytes(range(256)) * 4)
    f["badutf8"] = base / "bad.psl"
    f["badutf8"].write_bytes(b"1: A(X) >> B(X) \xff\xfe\n")
    f["undecodable"] = Path(os.fsdecode(bytes(base) + b"/\xff.psl"))
    shutil.copy(f["k_psl"], f["undecodable"])
    del main
    return f


def bad_paths(f: dict[str, Path], base: Path) -> dict[str, str]:
    """Paths no command can read as its input."""
    return {
        "missing": str(base / "does-not-exist.psl"),
        "folder": str(f["folder"]),
        "fifo": str(f["fifo"]),
        "dev-null": "/dev/null",
        "dev-zero": "/dev/zero",
        "dangling-symlink": str(f["dangling"]),
        "symlink-loop": str(f["loop"]),
        "empty-file": str(f["empty"]),
        "binary-file": str(f["binary"]),
        "bad-utf8": str(f["badutf8"]),
        "under-a-file": str(f["plain"]) + "/x.psl",
        "too-long": str(base / ("x" * 300)),
        "empty-string": "",
        "newline-name": str(base / "a\nb.psl"),
        "unicode-missing": str(base / "é中\u2028.psl"),
        "undecodable-missing": str(base / "\udcff.psl"),  # argv bytes that are not UTF-8
        "undecodable-existing": str(f["undecodable"]),
        "proc": "/proc/self/mem",
    }


def bad_outputs(f: dict[str, Path], base: Path, kind: str) -> dict[str, str]:
    """Output paths that cannot be written (``kind``: "file" or "folder")."""
    out = {
        "under-a-file": str(f["plain"]) + "/out",
        "read-only-fs": "/sys/pslc-hostile-out",
        "proc": "/proc/pslc-hostile-out",
        "too-long": str(base / ("y" * 300)),
        "empty-string": "",
        "fifo": str(f["fifo"]),
        "symlink-loop": str(f["loop"]),
        "dev-full": "/dev/full",
    }
    if kind == "folder":
        out["existing-file"] = str(f["plain"])
    else:
        out["existing-folder"] = str(f["folder"])
    return out


FLOATS = ["nan", "inf", "-inf", "-1", "0", "-0", "1e-320", "1e308", "1e400", "", "abc", "١", "１", "0x10",
          "1_0", " 1", "1e", "--"]
INTS = ["0", "-1", "99999999999999999999", "", "1.5", "abc", "١", "１", "1e3", "0x10", "-99999999999999999999"]
CHOICES = ["", "bogus", "ÄÖ", "\udcff", "a" * 5000]  # no NUL: a command line cannot hold one
STRINGS = ["", "\udcff", "é中", "a" * 10000, "-", "--", "'", "\n", "PSL"]


def option_values(param) -> list[tuple[str, bool]]:
    """(value, surely bad) pairs for a click option from its type."""
    import click

    t = param.type
    if isinstance(t, click.types.FloatParamType):
        return [(v, True) for v in FLOATS]
    if isinstance(t, click.types.IntParamType):
        return [(v, True) for v in INTS]
    if isinstance(t, click.Choice):
        vals = [(v, True) for v in CHOICES]
        return vals + [(str(c).upper(), False) for c in t.choices[:1]]
    return [(v, False) for v in STRINGS]


# -------------------------------------------------------------- damaged files ----
def damage(data: bytes) -> dict[str, bytes]:
    half = len(data) // 2
    return {
        "truncated-half": data[:half],
        "truncated-last-byte": data[:-1],
        "bad-utf8": data[:half] + b"\xff\xfe\xc3" + data[half:],
        "nul-bytes": data[:half] + b"\x00\x00" + data[half:],
        "crlf": data.replace(b"\n", b"\r\n"),
        "lone-cr": data.replace(b"\n", b"\r"),
        "bom": b"\xef\xbb\xbf" + data,
        "utf16": data.decode("utf-8", "replace").encode("utf-16"),
        "empty": b"",
        "whitespace": b" \t\n\n\t ",
        "doubled": data + data,
        "junk-tail": data + b"\x01\x02 ) ] } \" ' \\",
        "long-line": data + b"x" * 200_000 + b"\n",
    }


TSV_DAMAGE = {
    "extra-column": lambda d: d.replace(b"\n", b"\textra\n", 1),
    "missing-column": lambda d: b"\n".join(line.rsplit(b"\t", 1)[0] for line in d.split(b"\n")),
    "value-nan": lambda d: d.replace(b"0.9", b"nan").replace(b"\t1\n", b"\tnan\n"),
    "value-inf": lambda d: d.replace(b"0.9", b"inf").replace(b"\t1\n", b"\tinf\n"),
    "value-2": lambda d: d.replace(b"0.9", b"2").replace(b"\t1\n", b"\t2\n"),
    "value-neg": lambda d: d.replace(b"0.9", b"-0.5").replace(b"\t1\n", b"\t-1\n"),
    "value-empty": lambda d: d.replace(b"0.9", b"").replace(b"\t1\n", b"\t\n"),
    "value-word": lambda d: d.replace(b"0.9", b"high").replace(b"\t1\n", b"\thigh\n"),
    "header": lambda d: b"a\tb\tvalue\n" + d,
    "huge-constant": lambda d: b"z" * 1_000_000 + d[d.index(b"\t"):],
    "unicode-constants": lambda d: d.replace(b"alice", "\u00e9\u4e2d\U0001f600".encode()),
    "tab-only-line": lambda d: d + b"\t\t\n",
    "quoted": lambda d: d.replace(b"alice", b'"alice"'),
}


CONFIG_DAMAGE = {  # config.json with wrong types and bad paths (the lenient JSON of the reference)
    "nul-in-path": lambda d: d.replace(b"data/knows_obs.tsv", b"data/kn\\u0000ows_obs.tsv"),
    "path-dev-zero": lambda d: d.replace(b'"data/knows_obs.tsv"', b'"/dev/zero"'),
    "path-folder": lambda d: d.replace(b'"data/knows_obs.tsv"', b'"data"'),
    "path-fifo": lambda d: d.replace(b'"data/knows_obs.tsv"', b'"../fifo"'),
    "path-absolute-missing": lambda d: d.replace(b'"data/knows_obs.tsv"', b'"/nonexistent/x.tsv"'),
    "path-number": lambda d: d.replace(b'"data/knows_obs.tsv"', b"5"),
    "path-list-of-lists": lambda d: d.replace(b'"data/knows_obs.tsv"', b'["a", ["b"]]'),
    "observations-string": lambda d: d.replace(b'["data/knows_obs.tsv"]', b'"data/knows_obs.tsv"'),
    "observations-number": lambda d: d.replace(b'["data/knows_obs.tsv"]', b"3"),
    "observations-table": lambda d: d.replace(b'["data/knows_obs.tsv"]', b'{"a": 1}'),
    "predicate-list": lambda d: d.replace(b'"Knows/2": {', b'"Knows/2": [{', 1).replace(
        b'/* truth is only for evaluation */\n        },', b"}],", 1),
    "predicate-null": lambda d: d.replace(b"'Lived/2': {", b"'Lived/2': null, 'X/1': {", 1),
    "arity-zero": lambda d: d.replace(b"Lived/2", b"Lived/0"),
    "arity-huge": lambda d: d.replace(b"Lived/2", b"Lived/99999999999999999999"),
    "arity-unicode": lambda d: d.replace(b"Lived/2", "Lived/\u0662".encode()),
    "name-unicode": lambda d: d.replace(b"Lived/2", "L\u00efved/2".encode()),
    "name-space": lambda d: d.replace(b"Lived/2", b"Li ved/2"),
    "rules-number": lambda d: d.replace(b'"knows.psl"', b"5"),
    "rules-missing": lambda d: d.replace(b'"knows.psl"', b'"nope.psl"'),
    "rules-folder": lambda d: d.replace(b'"knows.psl"', b'"data"'),
    "rules-inline-bad": lambda d: d.replace(b'"knows.psl"', b'["1: Knows(A) >> ", 3]'),
    "rules-inline-nan": lambda d: d.replace(b'"knows.psl"', b'["nan: Knows(A, B) >> Knows(B, A)"]'),
    "options-list": lambda d: d.replace(b'{"inference.normalize": "false"}', b"[1]"),
    "predicates-list": lambda d: b'{"rules": "knows.psl", "predicates": [1, 2]}',
    "top-list": lambda d: b"[1, 2]",
    "top-string": lambda d: b'"x"',
    "deep": lambda d: b"[" * 100_000 + b"]" * 100_000,
    "dup-key": lambda d: d.replace(b"'Lived/2': {", b"'Knows/2': {", 1),
}


@contextlib.contextmanager
def swapped(path: Path, data: bytes | None, kind: str = "file"):
    """``path`` replaced for the duration: by ``data``, or by a folder/FIFO/link."""
    keep = path.with_name(path.name + ".keep")
    os.replace(path, keep)
    try:
        if kind == "file":
            path.write_bytes(data)
        elif kind == "folder":
            path.mkdir()
        elif kind == "fifo":
            os.mkfifo(path)
        elif kind == "dangling":
            path.symlink_to(path.with_name("nowhere"))
        elif kind == "loop":
            path.symlink_to(path)
        elif kind == "dev-zero":
            path.symlink_to("/dev/zero")
        yield
    finally:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
        os.replace(keep, path)


# --------------------------------------------------------------------- cases ----
def base_invocations(f: dict[str, Path], w: Path) -> dict[str, list[list[str]]]:
    """Valid invocations per command (each must exit 0 or 1 as is)."""
    K, KD = str(f["k_psl"]), str(f["k_data"])
    atom = "Knows('alice', 'carol')"
    return {
        "lint": [["lint", K], ["lint", str(f["p_psl"])], ["lint", str(f["k_config"])]],
        "fmt": [["fmt", "--check", K], ["fmt", "--diff", str(f["s_psl"])]],
        "rule": [["rule", "PSL201"]],
        "rules": [["rules"], ["rules", "show", "paper"], ["rules", "path", "paper"],
                  ["rules", "copy", "paper", "-o", str(w / "copied")]],
        "docs": [["docs"], ["docs", "language"]],
        "infer": [["infer", K, "--data", KD, "-o", str(w / "out"), "-q"],
                  ["infer", str(f["p_psl"]), "--data", str(f["p_data"]), "-o", str(w / "sout"), "-q", "--stream",
                   "--batch-mb", "0.01"]],
        "compile": [["compile", K, "--data", KD, "-o", str(w / "prog.npz"), "-q"]],
        "learn": [["learn", K, "--data", KD, "-o", str(w / "learned.psl"), "-q", "--steps", "2"]],
        "eval": [["eval", str(f["k_out"]), "--truth", KD]],
        "audit": [["audit", K, "--data", KD]],
        "explain": [["explain", K, "--data", KD, "--atom", atom]],
        "extract": [["extract", "--dataset", "generated", str(f["scenes"]), "-o", str(w / "x"), "-q", "--limit", "1"]],
        "corrupt": [["corrupt", str(f["image"]), "--corruption", "fog", "--severity", "1", "-o", str(w / "c.png"),
                     "-q"]],
        "generate": [["generate", "-n", "1", "--size", "64", "128", "-o", str(w / "g"), "-q"]],
        "experiment": [["experiment", "--quick", "--print-config"]],
        "example": [["example", "-o", str(w / "e"), "--images", "1", "--objects", "2", "-q"]],
    }


INPUT_OPTIONS = {"--data", "--schema", "--config", "--truth", "--frost-dir", "--classmap"}
OUTPUT_OPTIONS = {"-o", "--output", "--report", "--overlay"}
HEAVY = {"experiment"}  # only options that fail before any work are varied


def _opt_name(param) -> str:
    return next((o for o in param.opts if o.startswith("--")), param.opts[0])


def _replace_opt(argv: list[str], opts: list[str], value: str, nargs: int = 1) -> list[str]:
    out = list(argv)
    for o in opts:
        if o in out:
            i = out.index(o)
            del out[i:i + 1 + nargs]
    return out + [opts[0]] + ([value] * nargs if nargs > 1 else [value])


def option_cases(f, w) -> list[Case]:
    import click

    from pslc.cli import cli

    ctx = click.Context(cli)
    cases: list[Case] = []
    bases = base_invocations(f, w)
    for name, invocations in bases.items():
        cmd = cli.get_command(ctx, name)
        for argv in invocations[:1] if name != "infer" else invocations:
            for param in cmd.params:
                if not isinstance(param, click.Option) or param.is_flag or "--help" in param.opts:
                    continue
                opt = _opt_name(param)
                if name == "infer" and "--stream" in argv and opt not in ("--batch-mb", "--partition-by",
                                                                          "--schema", "--data", "-o", "--output"):
                    continue
                if name in HEAVY and opt not in ("--output",):
                    continue
                vals = option_values(param)
                if opt in INPUT_OPTIONS:
                    vals = [(v, True) for v in bad_paths(f, w).values()]
                elif opt in OUTPUT_OPTIONS:
                    vals = [(v, True) for v in bad_outputs(f, w, "folder" if name in (
                        "infer", "extract", "generate", "example", "experiment") else "file").values()]
                    if name == "extract" and opt == "--overlay":
                        vals = [(v, True) for v in bad_outputs(f, w, "folder").values()]
                nargs = param.nargs if param.nargs and param.nargs > 1 else 1
                for v, bad in vals:
                    # a --partition-by/--address string is not surely bad; an --address only with ray
                    if opt == "--address":
                        continue
                    a = _replace_opt(argv, list(param.opts), v, nargs)
                    if name == "experiment":
                        a = [x for x in a if x != "--print-config"] + ["--print-config"]
                    cases.append(Case(name, a, f"{opt}={v[:40]!r}", bad=bad, writes=(str(w),)))
    return cases


def argument_cases(f, w) -> list[Case]:
    """Bad positional arguments."""
    cases = []
    bp = bad_paths(f, w)
    K, KD = str(f["k_psl"]), str(f["k_data"])
    for what, p in bp.items():
        cases += [
            Case("lint", ["lint", p], f"FILE={what}", bad=True),
            Case("fmt", ["fmt", "--check", p], f"FILE={what}", bad=True),
            Case("infer", ["infer", p, "--data", KD, "-o", str(w / "o"), "-q"], f"MODEL={what}", bad=True,
                 writes=(str(w),)),
            Case("infer", ["infer", p, "-o", str(w / "o"), "-q"], f"CONFIG={what}", bad=True, writes=(str(w),)),
            Case("compile", ["compile", p, "--data", KD, "-o", str(w / "p.npz"), "-q"], f"MODEL={what}", bad=True,
                 writes=(str(w),)),
            Case("learn", ["learn", p, "--data", KD, "-o", str(w / "l.psl"), "-q", "--steps", "1"], f"MODEL={what}",
                 bad=True, writes=(str(w),)),
            Case("audit", ["audit", p, "--data", KD], f"MODEL={what}", bad=True),
            Case("audit", ["audit", p], f"MODEL={what} no data", bad=True),
            Case("explain", ["explain", p, "--data", KD, "--atom", "Knows('a', 'b')"], f"MODEL={what}", bad=True),
            Case("eval", ["eval", p, "--truth", KD], f"PREDICTIONS={what}", bad=True),
            Case("extract", ["extract", "--dataset", "generated", p, "-o", str(w / "x"), "-q"], f"PATH={what}",
                 bad=True, writes=(str(w),)),
            Case("corrupt", ["corrupt", p, "--corruption", "fog", "--severity", "1", "-o", str(w / "c.png"), "-q"],
                 f"IMAGE={what}", bad=True, writes=(str(w),)),
            Case("experiment", ["experiment", p, "--print-config"], f"CONFIG={what}", bad=True),
            Case("docs", ["docs", p], f"NAME={what}", bad=True),
            Case("rules", ["rules", "show", p], f"NAME={what}", bad=True),
            Case("rules", ["rules", "copy", "paper", "-o", p], f"-o={what}", bad=what not in (
                "missing", "unicode-missing", "newline-name"), writes=(str(w),)),
        ]
    for what, v in [("empty", ""), ("unicode", "é中"), ("long", "P" * 10000), ("undecodable", "PSL\udcff201"),
                    ("lower", "psl201"), ("huge", "PSL99999999999999999999"), ("dots", "../../README"),
                    ("abs", "/etc/passwd"), ("glob", "*"), ("dash", "-")]:
        cases += [Case("rule", ["rule", v], f"CODE={what}", bad=what != "lower"),
                  Case("docs", ["docs", v], f"NAME={what}", bad=True),
                  Case("docs", ["docs", "--path", v], f"--path NAME={what}", bad=True),
                  Case("rules", ["rules", "show", v], f"NAME={what}", bad=True),
                  Case("rules", ["rules", "path", v], f"NAME={what}", bad=True),
                  Case("rules", ["rules", "copy", v, "-o", str(w / "c")], f"NAME={what}", bad=True,
                       writes=(str(w),)),
                  Case("rules", ["rules", v], f"SUB={what}", bad=True),
                  Case("explain", [v], f"explain CODE={what}", bad=True),
                  Case("explain", ["explain", K, "--data", KD, "--atom", v], f"--atom={what}", bad=True),
                  Case("explain", ["explain", K, "--data", KD, "--object", v], f"--object={what}", bad=True),
                  Case("eval", ["eval", str(f["k_out"]), "--truth", KD, "--category", v], f"--category={what}",
                       bad=True),
                  Case("infer", ["infer", K, "--data", KD, "-o", str(w / "o"), "-q", "--category", v],
                       f"--category={what}", bad=True, writes=(str(w),)),
                  Case("learn", ["learn", K, "--data", KD, "-o", str(w / "l.psl"), "-q", "--steps", "1",
                                 "--category", v], f"--category={what}", bad=True, writes=(str(w),)),
                  Case("lint", ["lint", K, "--select", v], f"--select={what}", bad=what not in ("lower", "glob")),
                  Case("lint", ["lint", K, "--ignore", v], f"--ignore={what}", bad=what not in ("lower", "glob")),
                  Case("infer", ["infer", str(f["p_psl"]), "--data", str(f["p_data"]), "-o", str(w / "so"), "-q",
                                 "--stream", "--partition-by", v], f"--partition-by={what}", bad=True,
                       writes=(str(w),))]
    for c in cases:
        if c.cmd == "explain" and c.argv[0] != "explain":
            c.argv = ["explain"] + c.argv
        if "undecodable-existing" in c.what:  # a real file under a name that is not UTF-8
            c.bad = False
    # atoms that name no target, or are not atoms
    for atom in ["Knows('alice')", "Knows('alice', 'carol', 'x')", "Lived('alice', 'paris')", "Nope('a', 'b')",
                 "Knows(alice, carol)", "Knows('alice', 'zed')", "Knows('a' 'b')", "Knows(", ")", "1: A(X) >> B(X)",
                 "Knows('alice', 'carol') & Knows('bob', 'alice')", "Knows('é中', '\udcff')"]:
        cases.append(Case("explain", ["explain", K, "--data", KD, "--atom", atom], f"--atom={atom!r}", bad=True))
    cases.append(Case("explain", ["explain", K, "--data", KD], "no --atom", bad=True))
    cases.append(Case("explain", ["explain", K, "--data", KD, "--atom", "Knows('alice', 'carol')", "--object", "a"],
                      "--atom and --object", bad=True))
    cases.append(Case("explain", ["explain", K, "--data", KD, "--image", "x"], "--image alone", bad=True))
    cases.append(Case("explain", ["explain", K, "--atom", "Knows('alice', 'carol')"], "no --data", bad=True))
    cases.append(Case("infer", ["infer", K, "-o", str(w / "o")], "no --data", bad=True, writes=(str(w),)))
    cases.append(Case("learn", ["learn", K, "--data", KD], "no -o", bad=True))
    cases.append(Case("learn", ["learn", K, "--data", KD, "-o", K, "-q", "--steps", "1"], "-o is MODEL", bad=True))
    cases.append(Case("learn", ["learn", K, "--data", KD, "-o", str(w / "l.psl"), "--in-place", "-q", "--steps", "1"],
                      "-o and --in-place", bad=True, writes=(str(w),)))
    cases.append(Case("compile", ["compile", K, "--data", KD, "-o", K, "-q"], "-o is MODEL", bad=True))
    cases.append(Case("compile", ["compile", K, "--data", KD, "-o", str(f["k_data"] / "knows_obs.tsv"), "-q"],
                      "-o is a data file", bad=True))
    cases.append(Case("infer", ["infer", K, "--data", KD, "-o", KD, "-q"], "-o is the data folder", bad=True))
    cases.append(Case("infer", ["infer", K, "--data", KD, "-o", str(f["k_psl"].parent), "-q", "--force"],
                      "-o is the model's folder --force", bad=False, writes=(str(f["k_psl"].parent / "KNOWS.tsv"),
                                                                             str(f["k_psl"].parent / "summary.json"))))
    cases.append(Case("infer", ["infer", K, "--data", KD, "-o", KD, "-q", "--force"], "-o is the data folder --force",
                      bad=False, writes=(str(f["k_data"] / "KNOWS.tsv"), str(f["k_data"] / "summary.json"))))
    cases.append(Case("audit", ["audit", K, "--data", KD, "-o", K], "-o is MODEL", bad=True))
    cases.append(Case("eval", ["eval", str(f["k_out"]), "--truth", KD, "-o", str(f["k_out"] / "KNOWS.tsv")],
                      "-o is the predictions", bad=True))
    cases.append(Case("extract", ["extract", "--dataset", "a2d2", str(f["scenes"]), "-o", str(w / "x"), "-q"],
                      "wrong --dataset", bad=True, writes=(str(w),)))
    cases.append(Case("extract", ["extract", "--dataset", "generated", str(f["scenes"]), "-o", str(f["scenes"]),
                                  "-q"], "-o is the input", bad=True))
    cases.append(Case("extract", ["extract", "--dataset", "generated", str(f["scenes"]), "-o", str(w / "x"), "-q",
                                  "--severity", "3"], "--severity without --corruption", bad=True, writes=(str(w),)))
    cases.append(Case("corrupt", ["corrupt", str(f["image"]), "--corruption", "fog", "--severity", "1", "-o",
                                  str(f["image"]), "-q"], "-o is IMAGE", bad=False, writes=(str(f["image"]),)))
    cases.append(Case("generate", ["generate", "-n", "1", "--size", "1", "1", "-o", str(w / "g1"), "-q"],
                      "--size 1 1", bad=True, writes=(str(w),)))
    cases.append(Case("generate", ["generate", "-n", "1", "--size", "100000", "100000", "-o", str(w / "g2"), "-q"],
                      "--size huge", bad=True, writes=(str(w),), timeout=60))
    cases.append(Case("fmt", ["fmt", "-"], "stdin bad utf-8-ish", stdin="1: A(X) >> B(X) \udcff\n", bad=True))
    cases.append(Case("lint", ["lint", "-"], "stdin NUL", stdin="1: A(X) >> B(X)\x00\n", bad=True))
    cases.append(Case("lint", ["lint", "-"], "stdin surrogate", stdin="1: A(X) >> B(X) \udcff\n", bad=True))
    cases.append(Case("lint", ["lint", "-", "-"], "stdin twice", stdin="1: A(X) >> B(X)\n"))
    return cases


def damaged_input_cases(f, w) -> list[tuple[Path, bytes | None, str, list[Case]]]:
    """(file, new content or None, kind, cases run while it is swapped in)."""
    K, KD, KC, KDD = str(f["k_psl"]), str(f["k_data"]), str(f["k_config"]), str(f["k_dotdata"])
    P, PD = str(f["p_psl"]), str(f["p_data"])
    o = str(w / "o")

    def data_cases(tag):
        return [Case("infer", ["infer", K, "--data", KD, "-o", o, "-q", "--force"], tag, writes=(str(w),)),
                Case("infer", ["infer", KC, "-o", o, "-q", "--force"], tag + " (config)", writes=(str(w),)),
                Case("infer", ["infer", K, "--data", KDD, "-o", o, "-q", "--force"], tag + " (.data)",
                     writes=(str(w),)),
                Case("audit", ["audit", K, "--data", KD], tag),
                Case("learn", ["learn", K, "--data", KD, "-o", str(w / "l.psl"), "-q", "--steps", "1", "--force"],
                     tag, writes=(str(w),)),
                Case("eval", ["eval", str(f["k_out"]), "--truth", KD], tag),
                Case("compile", ["compile", K, "--data", KD, "-o", str(w / "p.npz"), "-q", "--force"], tag,
                     writes=(str(w),)),
                Case("explain", ["explain", K, "--data", KD, "--atom", "Knows('alice', 'carol')"], tag)]

    def stream_cases(tag):
        return [Case("infer", ["infer", P, "--data", PD, "-o", str(w / "so"), "-q", "--force", "--stream",
                               "--batch-mb", "0.01"], tag, writes=(str(w),)),
                Case("infer", ["infer", P, "--data", PD, "-o", str(w / "mo"), "-q", "--force"], tag + " (in memory)",
                     writes=(str(w),))]

    def rule_cases(path, tag):
        return [Case("lint", ["lint", str(path)], tag),
                Case("fmt", ["fmt", "--check", str(path)], tag),
                Case("fmt", ["fmt", str(path)], tag + " (in place)", writes=(str(path),)),
                Case("infer", ["infer", str(path), "--data", KD, "-o", o, "-q", "--force"], tag, writes=(str(w),)),
                Case("audit", ["audit", str(path)], tag),
                Case("learn", ["learn", str(path), "--data", KD, "-o", str(w / "l.psl"), "-q", "--steps", "1",
                               "--force"], tag, writes=(str(w),))]

    out = []
    for tsv in sorted(f["k_data"].glob("*.tsv")):
        data = tsv.read_bytes()
        variants = {**damage(data), **{k: fn(data) for k, fn in TSV_DAMAGE.items()}}
        for what, blob in variants.items():
            out.append((tsv, blob, "file", data_cases(f"{tsv.name} {what}")))
        for kind in ("folder", "fifo", "dangling", "loop", "dev-zero"):
            out.append((tsv, None, kind, [c for c in data_cases(f"{tsv.name} is a {kind}")
                                          if c.cmd not in ("eval",) or "truth" in tsv.name]))
    for cfg in (f["k_config"], f["k_dotdata"], f["k_config"].parent / "configs" / "config.yaml"):
        data = cfg.read_bytes()
        variants = damage(data)
        if cfg == f["k_config"]:
            variants.update({k: fn(data) for k, fn in CONFIG_DAMAGE.items()})
        for what, blob in variants.items():
            tag = f"{cfg.name} {what}"
            cs = [Case("infer", ["infer", str(cfg), "-o", o, "-q", "--force"], tag, writes=(str(w),)),
                  Case("infer", ["infer", K, "--data", str(cfg), "-o", o, "-q", "--force"], tag, writes=(str(w),)),
                  Case("lint", ["lint", str(cfg)], tag),
                  Case("fmt", ["fmt", "--check", str(cfg)], tag),
                  Case("eval", ["eval", str(f["k_out"]), "--truth", str(cfg)], tag),
                  Case("audit", ["audit", K, "--data", str(cfg)], tag)]
            out.append((cfg, blob, "file", cs))
    for schema in (f["k_schema"], f["p_schema"]):
        data = schema.read_bytes()
        for what, blob in damage(data).items():
            tag = f"{schema.name} {what}"
            cs = [Case("lint", ["lint", K if schema == f["k_schema"] else P], tag),
                  Case("infer", ["infer", K, "--data", KD, "-o", o, "-q", "--force"], tag, writes=(str(w),))
                  if schema == f["k_schema"] else stream_cases(tag)[0]]
            out.append((schema, blob, "file", cs))
    for rules in (f["k_psl"], f["s_psl"]):
        data = rules.read_bytes()
        for what, blob in damage(data).items():
            out.append((rules, blob, "file", rule_cases(rules, f"{rules.name} {what}")))
    # the paper's data, streamed
    for tsv in sorted(f["p_data"].glob("*_obs.tsv"))[:2] + sorted(f["p_data"].glob("*_targets.tsv")):
        data = tsv.read_bytes()
        for what in ("truncated-half", "bad-utf8", "nul-bytes", "crlf", "lone-cr", "bom", "empty", "junk-tail"):
            out.append((tsv, damage(data)[what], "file", stream_cases(f"{tsv.name} {what}")))
        for kind in ("folder", "fifo", "dangling"):
            out.append((tsv, None, kind, stream_cases(f"{tsv.name} is a {kind}")))
    return out


def stream_state_cases(f, w) -> list[tuple[str, bytes | None, str]]:
    """Damaged resume state of ``infer --stream``: (file under .pslc-stream, content, kind)."""
    return [("manifest.json", b"{", "file"), ("manifest.json", b"[]", "file"), ("manifest.json", b"null", "file"),
            ("manifest.json", None, "folder"), ("spilled.json", b"{", "file"), ("spilled.json", b"{}", "file"),
            ("spilled.json", b"[1]", "file"), ("spilled.json", None, "folder"), ("batches/b00000.json", b"{", "file"),
            ("batches/b00000.json", b"{}", "file"), ("batches", b"x", "file"), ("spill", b"x", "file"),
            ("", b"x", "state-is-file")]


# ---------------------------------------------------------------------- runner ----
class Runner:
    def __init__(self, base: Path, verbose: bool = False):
        self.base, self.verbose = base, verbose
        self.n, self.failures, self.by_cmd = 0, [], {}

    def run(self, case: Case) -> Result:
        work = self.base / "work"
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
        work.mkdir(exist_ok=True)
        before = _digest(self.base / "fx")
        rc, out, err = run_main(case.argv, case.stdin, case.timeout)
        after = _digest(self.base / "fx")
        res = Result(case, rc, out, err, judge(case, rc, out, err, before, after))
        self.n += 1
        self.by_cmd[case.cmd] = self.by_cmd.get(case.cmd, 0) + 1
        if res.problems:
            self.failures.append(res)
            tail = (err or out).strip().splitlines()[-3:]
            print(f"FAIL {case.cmd} [{case.what}] {res.problems} rc={rc}: {' | '.join(tail)[:300]}", flush=True)
        elif self.verbose:
            print(f"ok   {case.cmd} [{case.what}] rc={rc}", flush=True)
        return res


def run_processes(r: Runner, f) -> None:
    """What only a real process shows: bytes on standard input that are not UTF-8, argv
    bytes that are not UTF-8, and the language server fed garbage."""
    import subprocess

    K = os.fsencode(str(f["k_psl"]))
    runs = [
        ("lint", [b"lint", b"-"], b"1: A(X) >> B(X) \xff\xfe\n"),
        ("lint", [b"lint", b"-"], b"\x00\x01\x02"),
        ("fmt", [b"fmt", b"-"], b"1: A(X) >> B(X) \xff\n"),
        ("fmt", [b"fmt", b"-"], b"\xef\xbb\xbf1: A(X) >> B(X)\r\n"),
        ("lint", [b"lint", b"/tmp/\xff\xfe-missing.psl"], b""),
        ("lint", [b"lint", os.fsencode(str(f["undecodable"]))], b""),
        ("fmt", [b"fmt", b"--check", os.fsencode(str(f["undecodable"]))], b""),
        ("infer", [b"infer", K, b"--data", b"/tmp/\xff-missing", b"-o", b"/tmp/\xff-out"], b""),
        ("lsp", [b"lsp"], b"garbage\r\n\r\n"),
        ("lsp", [b"lsp"], b"Content-Length: 5\r\n\r\n{]}{}"),
        ("lsp", [b"lsp"], b"Content-Length: 99999999999999999999\r\n\r\n{}"),
        ("lsp", [b"lsp"], b"Content-Length: -1\r\n\r\n"),
        ("lsp", [b"lsp"], b'Content-Length: 52\r\n\r\n{"jsonrpc":"2.0","id":1,"method":"initialize","params":5}'),
    ]
    for cmd, argv, stdin in runs:
        case = Case(cmd, [os.fsdecode(a) for a in argv], f"process {argv[-1][:30]!r} stdin {stdin[:20]!r}")
        try:
            p = subprocess.run([sys.executable, "-m", "pslc", *argv], input=stdin, capture_output=True, check=False,
                               timeout=60, cwd=str(f["k_psl"].parent))
            rc, out, err = p.returncode, p.stdout.decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace")
        except subprocess.TimeoutExpired:
            rc, out, err = "timeout", "", ""
        if cmd == "lsp" and rc not in ("timeout",):
            case.ok_codes = (0, 1)
        res = Result(case, rc, out, err, judge(case, rc, out, err, {}, {}))
        r.n += 1
        r.by_cmd[cmd] = r.by_cmd.get(cmd, 0) + 1
        if res.problems:
            r.failures.append(res)
            tail = (err or out).strip().splitlines()[-3:]
            print(f"FAIL {cmd} [{case.what}] {res.problems} rc={rc}: {' | '.join(tail)[:300]}", flush=True)
        elif r.verbose:
            print(f"ok   {cmd} [{case.what}] rc={rc}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--part", default="options,arguments,damaged,state,processes")
    ap.add_argument("-v", action="store_true")
    args = ap.parse_args(argv)
    import resource

    # a reader that never stops (/dev/zero) ends in MemoryError here, not in the machine's OOM killer
    resource.setrlimit(resource.RLIMIT_DATA, (3 << 30, resource.getrlimit(resource.RLIMIT_DATA)[1]))
    only = set(filter(None, args.only.split(",")))
    parts = set(args.part.split(","))
    base = Path(tempfile.mkdtemp(prefix="pslc-hostile-"))
    here = os.getcwd()
    os.chdir(base)  # `-o ""` and friends write into the working folder
    try:
        fx = base / "fx"
        fx.mkdir()
        f = build_fixtures(fx)
        w = base / "work"
        r = Runner(base, args.v)
        keep = lambda c: not only or c.cmd in only
        if "options" in parts:
            for c in option_cases(f, w):
                if keep(c):
                    r.run(c)
        if "arguments" in parts:
            for c in argument_cases(f, w):
                if keep(c):
                    r.run(c)
        if "damaged" in parts:
            for path, blob, kind, cases in damaged_input_cases(f, w):
                cases = [c for c in cases if keep(c)]
                if not cases:
                    continue
                with swapped(path, blob, kind):
                    for c in cases:
                        c.writes = tuple(c.writes) + (str(path),)
                        r.run(c)
        if "state" in parts and keep(Case("infer", [], "")):
            run_state(r, f, w)
        if "processes" in parts:
            run_processes(r, f)
        print(f"\n{r.n} cases, {len(r.failures)} failures; per command: {dict(sorted(r.by_cmd.items()))}")
        return 1 if r.failures else 0
    finally:
        os.chdir(here)
        shutil.rmtree(base, ignore_errors=True)


def _interrupted_stream(argv: list[str]) -> None:
    """Run ``infer --stream`` and stop it after its first batch, as a Ctrl-C would: the
    resume state (manifest, spill, the first batch) stays in the output folder."""
    from pslc.stream import run

    real = run.run_map

    def first_then_stop(*a, **k):
        for i, doc in enumerate(real(*a, **k)):
            if i == 1:
                raise KeyboardInterrupt
            yield doc

    run.run_map = first_then_stop
    try:
        rc, _, e = run_main(argv)
    finally:
        run.run_map = real
    assert rc == 130, (rc, e)


def run_state(r: Runner, f, w) -> None:
    """Damage the resume state of an interrupted ``infer --stream`` and run it again."""
    P, PD = str(f["p_psl"]), str(f["p_data"])
    for rel, blob, kind in stream_state_cases(f, w):
        out = r.base / "state-out"
        shutil.rmtree(out, ignore_errors=True)
        argv = ["infer", P, "--data", PD, "-o", str(out), "-q", "--stream", "--batch-mb", "0.01"]
        _interrupted_stream(argv)
        state = out / ".pslc-stream"
        assert (state / "manifest.json").is_file() and (state / "spilled.json").is_file()
        target = state / rel
        if kind == "state-is-file":
            shutil.rmtree(state)
            state.write_bytes(blob)
        else:
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
            target.parent.mkdir(parents=True, exist_ok=True)
            if kind == "folder":
                target.mkdir()
            else:
                target.write_bytes(blob)
        r.run(Case("infer", argv, f"stream state {rel or '.pslc-stream'} {kind} {blob!r:.20}",
                   writes=(str(out),)))


if __name__ == "__main__":
    sys.exit(main())
