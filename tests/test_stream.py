"""Streaming inference (`pslc infer --stream`): partition detection, chunked reading,
buckets, equality with the in-memory path, resuming, and errors."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main
from pslc.data.synthetic import generate_paper_data
from pslc.data.tsv import parse_table
from pslc.executor import Executor
from pslc.front import model_from_text
from pslc.stream import run as stream_run
from pslc.stream.partition import detect
from pslc.stream.spill import bucket_of, iter_tables

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "12x6", 12, 6, seed=3)


def read_tsv(path: Path) -> dict:
    out = {}
    for line in path.read_text().splitlines():
        *args, v = line.split("\t")
        out[tuple(args)] = float(v)
    return out


# -- partition detection -------------------------------------------------------------------
def test_the_paper_model_is_partitioned_by_the_image():
    from pslc.api import load

    part, why = detect(load(PAPER))
    assert part is not None, why
    assert part.variable == "I" and set(part.positions.values()) == {2}
    assert set(part.positions) == {"ISTYPE", "DISTANCE", "HASCOLOR", "INTERSECTIONUNDER", "INTERSECTIONBEHIND"}


def test_a_rule_that_links_two_partitions_is_found():
    m = model_from_text("1: Near(A, B, I) & T(B, I) >> T(A, I) ^2\n1: T(A, I) & Same(I, J) >> T(A, J) ^2\n")
    part, why = detect(m)
    assert part is None and "no variable is shared" in why
    part, why = detect(m, "I")
    assert part is None and why == "T on line 2 does not have I as an argument"


def test_partition_by_names_the_variable_and_checks_it():
    m2 = model_from_text("1: Link(A, B, G) & T(B, G) >> T(A, G) ^2\n1.0 * T(+A, G) = 1.0 .\n")
    part, why = detect(m2, "G")
    assert part is not None, why
    assert part.positions == {"LINK": 2, "T": 1}
    part, why = detect(m2, "B")
    assert part is None and why == "T on line 1 does not have B as an argument"


def test_a_summed_or_constant_argument_does_not_partition():
    m = model_from_text("1: P(A, 'x') >> T(A, 'x') ^2\n")
    part, _ = detect(m)
    assert part is not None and part.positions == {"P": 0, "T": 0}  # A, not the constant
    m = model_from_text("1: P(A, I) >> T(A, I) ^2\n1.0 * T(+A, I) = 1.0 .\n1.0 * T(A, +I) <= 5 .\n")
    assert detect(m)[0] is None


# -- chunked reading ----------------------------------------------------------------------
TEXT = "\ufeffa\tb\t0.5\n\nc\td\t1\r\nel\tfg\t0.25\n  h\ti\t0\t\n" + "".join(f"x{k}\ty{k % 7}\t0.{k}\n" for k in range(40))


def _concat(tables):
    cols = [np.concatenate([t.columns[j] for t in tables]) for j in range(2)]
    return cols, np.concatenate([t.values for t in tables]), np.concatenate([t.lines for t in tables])


@pytest.mark.parametrize("chunk", [16, 33, 100, 1 << 20])
def test_chunks_read_as_the_whole_file(tmp_path, chunk):
    p = tmp_path / "p_obs.tsv"
    p.write_bytes(TEXT.encode())
    whole = parse_table(TEXT.encode()[3:], str(p), 2, "observations")
    tables = [t for t in iter_tables(str(p), 2, "observations", "P", chunk_bytes=chunk) if len(t)]
    if chunk < len(TEXT):
        assert len(tables) > 1
    cols, vals, lines = _concat(tables)
    for j in range(2):
        assert [c.rstrip(b"\0") for c in cols[j].tolist()] == [c.rstrip(b"\0") for c in whole.columns[j].tolist()]
    assert vals.tolist() == whole.values.tolist()
    assert lines.tolist() == whole.lines.tolist()


@pytest.mark.parametrize("chunk", [24, 1 << 20])
def test_errors_in_later_chunks_have_the_files_line_numbers(tmp_path, chunk):
    rows = [f"o{k}\timg{k}\t0.5" for k in range(30)]
    rows[17] = "o17\timg17\t1.5"  # out of range
    rows[25] = "o25 img25 0.5"  # spaces
    rows[26] = "o26\timg26"  # no value column
    p = tmp_path / "p_obs.tsv"
    p.write_text("\n".join(rows) + "\n")
    diags = [d for t in iter_tables(str(p), 2, "observations", "P", chunk_bytes=chunk) for d in t.diagnostics]
    whole = parse_table(p.read_bytes(), str(p), 2, "observations").diagnostics
    assert sorted((d.code, d.line) for d in diags) == sorted((d.code, d.line) for d in whole)
    assert ("PSL409", 18) in [(d.code, d.line) for d in diags]


def test_the_error_cap_counts_the_rest(tmp_path):
    p = tmp_path / "p_obs.tsv"
    p.write_text("a\tb\t0.5\n" + "".join(f"o{k}\ti\t7\n" for k in range(60)))
    diags = [d for t in iter_tables(str(p), 2, "observations", "P", max_errors=5, chunk_bytes=64)
             for d in t.diagnostics]
    assert [d.code for d in diags].count("PSL409") == 5
    more = [d for d in diags if d.code == "PSL422"]
    assert len(more) == 1 and "and 55 more errors" in more[0].message


def test_a_constant_falls_in_the_same_bucket_in_any_column_width():
    a = np.array([b"img0001", b"img0002", b"x"], dtype="S8")
    b = np.array([b"img0001", b"img0002", b"x", b"a-much-longer-constant"], dtype="S24")
    assert bucket_of(a, 13).tolist() == bucket_of(b, 13)[:3].tolist()
    assert bucket_of(np.array(["img0001", "img0002", "x"]), 13).tolist() == bucket_of(a, 13).tolist()
    many = bucket_of(np.array([f"img{k:05d}".encode() for k in range(5000)]), 10)
    assert np.bincount(many, minlength=10).min() > 400  # spread evenly


# -- end to end ------------------------------------------------------------------------------
def test_stream_equals_the_in_memory_path(data, tmp_path):
    mem, st = tmp_path / "mem", tmp_path / "st"
    assert main(["infer", PAPER, "--data", str(data), "-o", str(mem), "-q", "--tolerance", "1e-10"]) == 0
    assert main(["infer", PAPER, "--data", str(data), "-o", str(st), "-q", "--tolerance", "1e-10",
                 "--stream", "--batch-mb", "0.01"]) == 0
    a, b = json.loads((mem / "summary.json").read_text()), json.loads((st / "summary.json").read_text())
    assert b["stream"]["batches"] >= 3 and b["stream"]["partitions"] == 12 and b["stream"]["partitioned_by"] == "I"
    assert abs(a["objective"] - b["objective"]) <= 1e-9 * abs(a["objective"])
    for k in ("ground_rules", "atoms", "potentials", "constraints", "status"):
        assert a[k] == b[k], k
    assert [{k: v for k, v in r.items() if k != "line"} for r in a["ground_rules_per_rule"]] == \
        [{k: v for k, v in r.items() if k != "line"} for r in b["ground_rules_per_rule"]]
    screened = "hinges_screened_out"  # how many hinges screening left out depends on the blocks solved
    assert {k: v for k, v in a["pslc_counts"].items() if k != screened} == \
        {k: v for k, v in b["pslc_counts"].items() if k != screened}
    va, vb = read_tsv(mem / "ISTYPE.tsv"), read_tsv(st / "ISTYPE.tsv")
    assert va.keys() == vb.keys() and len(vb) == 12 * 6 * 3
    per_object: dict = {}
    for (o, _, i), v in vb.items():
        per_object[o, i] = per_object.get((o, i), 0.0) + v
    assert max(abs(s - 1) for s in per_object.values()) < 2e-6  # three values written to 6 decimals
    assert not (st / stream_run.STATE).exists()  # the state is removed when done


def test_stream_from_a_runtime_config_with_inline_rows(data, tmp_path):
    cfg = {"rules": PAPER, "predicates": {
        "INTERSECTIONUNDER/3": {"observations": [str(data / "intersectionunder_obs.tsv")]},
        "INTERSECTIONBEHIND/3": {"observations": [str(data / "intersectionbehind_obs.tsv")]},
        "DISTANCE/3": {"observations": [str(data / "distance_obs.tsv")]},
        "HASCOLOR/3": {"observations": [["o00", "white", "img0000", "0.9"], ["o00", "blue", "img0000", "0.8"]]},
        "ISTYPE/3": {"targets": [str(data / "istype_targets.tsv")]}}}
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps(cfg))
    mem, st = tmp_path / "mem", tmp_path / "st"
    assert main(["infer", str(path), "-o", str(mem), "-q", "--tolerance", "1e-10"]) == 0
    assert main(["infer", str(path), "-o", str(st), "-q", "--tolerance", "1e-10", "--stream", "--batch-mb", "0.01"]) == 0
    a, b = json.loads((mem / "summary.json").read_text()), json.loads((st / "summary.json").read_text())
    assert a["ground_rules"] == b["ground_rules"]
    assert abs(a["objective"] - b["objective"]) <= 1e-9 * abs(a["objective"])


def _stream(model, data, out, **kw):
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.stream.run import StreamConfig, stream_infer

    part, _ = detect(model)
    cfg = StreamConfig(batch_bytes=kw.pop("batch_bytes", 3000), executor=Executor(workers=1))
    return stream_infer(model, data, out, part, solver=SolverConfig(tol_gap_abs=1e-10, tol_gap_rel=1e-10,
                                                                    tol_feas=1e-10), config=cfg)


def test_an_interrupted_run_resumes_where_it_stopped(data, tmp_path, monkeypatch):
    from pslc.api import load

    model = load(PAPER)
    fresh = _stream(model, data, tmp_path / "fresh")
    out = tmp_path / "run"
    real, calls = stream_run.run_batch, []

    def flaky(job, bucket):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(bucket)
        return real(job, bucket)

    monkeypatch.setattr(stream_run, "run_batch", flaky)
    with pytest.raises(KeyboardInterrupt):
        _stream(model, data, out)
    assert (out / stream_run.STATE / "batches").exists() and not (out / "ISTYPE.tsv").exists()
    assert len(list((out / stream_run.STATE / "batches").glob("*.json"))) == 3
    monkeypatch.setattr(stream_run, "run_batch", real)
    again = _stream(model, data, out)
    assert again["stream"]["resumed_batches"] == 3
    assert again["objective"] == pytest.approx(fresh["objective"], rel=1e-12)
    assert read_tsv(out / "ISTYPE.tsv") == read_tsv(tmp_path / "fresh" / "ISTYPE.tsv")


def test_changed_data_starts_over(data, tmp_path, monkeypatch):
    import shutil

    from pslc.api import load

    model = load(PAPER)
    mine = tmp_path / "data"
    shutil.copytree(data, mine)
    out = tmp_path / "run"
    real = stream_run.run_batch
    monkeypatch.setattr(stream_run, "run_batch", lambda job, b: (_ for _ in ()).throw(KeyboardInterrupt) if b[0] == 2
                        else real(job, b))
    with pytest.raises(KeyboardInterrupt):
        _stream(model, mine, out)
    monkeypatch.setattr(stream_run, "run_batch", real)
    rows = (mine / "hascolor_obs.tsv").read_text().splitlines()
    (mine / "hascolor_obs.tsv").write_text("\n".join(rows[:-3]) + "\n")
    again = _stream(model, mine, out)
    assert again["stream"]["resumed_batches"] == 0


def test_a_bad_row_stops_the_run_before_anything_is_solved(data, tmp_path, capsys):
    import shutil

    mine = tmp_path / "data"
    shutil.copytree(data, mine)
    lines = (mine / "distance_obs.tsv").read_text().splitlines()
    lines[40] = lines[40].rsplit("\t", 1)[0] + "\t1.7"
    (mine / "distance_obs.tsv").write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["infer", PAPER, "--data", str(mine), "-o", str(out), "-q", "--stream", "--batch-mb", "0.01"]) == 1
    err = capsys.readouterr().err
    assert "PSL409" in err and "distance_obs.tsv:41" in err
    assert not (out / "ISTYPE.tsv").exists() and not (out / stream_run.STATE).exists()


def test_a_conflict_inside_one_batch_is_reported_with_its_line(data, tmp_path, capsys):
    import shutil

    mine = tmp_path / "data"
    shutil.copytree(data, mine)
    lines = (mine / "hascolor_obs.tsv").read_text().splitlines()
    first = lines[5].rsplit("\t", 1)[0]
    lines.append(first + "\t0.0123")
    (mine / "hascolor_obs.tsv").write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    assert main(["infer", PAPER, "--data", str(mine), "-o", str(out), "-q", "--stream", "--batch-mb", "0.01"]) == 1
    err = capsys.readouterr().err
    assert "PSL410" in err and f"hascolor_obs.tsv:{len(lines)}" in err
    assert not (out / "ISTYPE.tsv").exists()


def test_stream_needs_a_partitioned_model(data, tmp_path, capsys):
    rules = tmp_path / "cross.psl"
    rules.write_text("1: DISTANCE(A, B, I) & ISTYPE(B, 'ped', J) >> ISTYPE(A, 'ped', I) ^2\n")
    assert main(["infer", str(rules), "--data", str(data), "-o", str(tmp_path / "o"), "-q", "--stream"]) == 1
    assert "PSL462" in capsys.readouterr().err
    assert main(["infer", PAPER, "--data", str(data), "-o", str(tmp_path / "o"), "-q", "--stream",
                 "--partition-by", "O"]) == 1
    assert "PSL462" in capsys.readouterr().err
    assert main(["infer", PAPER, "--data", str(data), "-o", str(tmp_path / "o"), "-q", "--stream", "--eval"]) == 1
    assert "PSL461" in capsys.readouterr().err


def test_stream_refuses_a_folder_with_other_files(data, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q", "--stream"]) == 1
    assert (out / "notes.txt").read_text() == "precious"


def test_batches_are_packed_from_consecutive_buckets_below_the_size():
    from pslc.stream.spill import pack

    sizes = [5, 1, 7, 3, 3, 9, 2, 2, 2, 6, 1, 1]
    groups = pack(sizes, 4)
    assert [b for g in groups for b in g] == list(range(len(sizes)))
    target = sum(sizes) / 4
    assert all(sum(sizes[b] for b in g) <= target or len(g) == 1 for g in groups)
    assert pack([0, 0, 0], 2) == [[0, 1, 2]] and pack([], 3) == [[]]


def test_the_spill_keeps_every_row_once_in_file_order(data, tmp_path):
    from pslc.api import load
    from pslc.data.config import load_spec
    from pslc.stream.spill import load_buckets, spill

    model = load(PAPER)
    part, _ = detect(model)
    spec = load_spec(str(data))
    res = spill(spec, {p.name: p.arity for p in model.predicates}, part.positions, tmp_path / "s", 7,
                chunk_bytes=200, flush_bytes=300, budget=2000)
    assert not res.errors and sum(res.sizes) > 0
    ref = next(r for r in res.sources if r.predicate == "DISTANCE")
    t = load_buckets(tmp_path / "s", list(range(7)), ref, 3)
    whole = parse_table((data / "distance_obs.tsv").read_bytes(), "x", 3, "observations")
    assert sorted(t.lines.tolist()) == whole.lines.tolist()  # each row once
    for b in range(7):  # within a bucket, in file order; a bucket holds whole images
        tb = load_buckets(tmp_path / "s", [b], ref, 3)
        assert tb.lines.tolist() == sorted(tb.lines.tolist())
        assert (bucket_of(tb.columns[2], 7) == b).all()
    assert len(list((tmp_path / "s").rglob("*.rec"))) > 7  # flushed as the budget filled


def _spilled(spec, model, part, store, **kw):
    from pslc.stream.spill import load_buckets, spill

    res = spill(spec, {p.name: p.arity for p in model.predicates}, part.positions, store, 5, **kw)
    tables = {}
    for ref in res.sources:
        for b in range(5):
            if ref.position is not None:
                t = load_buckets(store, [b], ref, 3)  # every predicate of the paper model has three arguments
                tables[ref.index, b] = ([c.tolist() for c in t.columns], t.lines.tolist(),
                                        None if t.values is None else t.values.tolist())
    return res, tables


@pytest.mark.parametrize("workers", [1, 2])
def test_the_spill_is_the_same_whatever_the_ranges_and_workers(data, tmp_path, workers):
    """Files cut into many small ranges (spilled in two processes or one) give every bucket
    the rows one reader gives it, in file order, with the same row count and sizes; line
    breaks of every kind and a byte-order mark at the start keep their line numbers."""
    import shutil

    from pslc.api import load
    from pslc.data.config import load_spec

    d = tmp_path / "d"
    shutil.copytree(data, d)
    f = d / "distance_obs.tsv"
    rows = f.read_bytes().split(b"\n")
    mixed = b"\xef\xbb\xbf" + b"".join(r + (b"\r\n", b"\n", b"\r")[k % 3] for k, r in enumerate(rows[:-1]))
    f.write_bytes(mixed + b"\n\n")
    model = load(PAPER)
    part, _ = detect(model)
    spec = load_spec(str(d))
    one, t_one = _spilled(spec, model, part, tmp_path / "one", range_bytes=10**9)
    many, t_many = _spilled(spec, model, part, tmp_path / "many", range_bytes=500, chunk_bytes=128,
                            executor=Executor(workers=workers))
    assert len(list((tmp_path / "many").rglob("*.rec"))) > 2 * len(list((tmp_path / "one").rglob("*.rec")))
    assert not one.errors and not many.errors
    assert (one.rows, one.sizes, one.bytes_read) == (many.rows, many.sizes, many.bytes_read)
    assert t_one == t_many
    dist = next(r for r in one.sources if r.predicate == "DISTANCE")
    lines = sorted(x for b in range(5) for x in t_one[dist.index, b][1])
    assert lines == list(range(1, len(rows)))  # one row per line, each line numbered as written


def test_errors_found_in_ranges_are_those_of_one_reader(data, tmp_path):
    import shutil

    from pslc.api import load
    from pslc.data.config import load_spec

    d = tmp_path / "d"
    shutil.copytree(data, d)
    f = d / "hascolor_obs.tsv"
    rows = f.read_text().splitlines()
    for k in range(3, len(rows), 7):
        rows[k] = rows[k].replace("\t", " ", 1)  # PSL4xx: not tab-separated
    f.write_text("\n".join(rows) + "\n")
    model = load(PAPER)
    part, _ = detect(model)
    spec = load_spec(str(d))
    one, _ = _spilled(spec, model, part, tmp_path / "one", range_bytes=10**9, max_errors=6)
    many, _ = _spilled(spec, model, part, tmp_path / "many", range_bytes=400, chunk_bytes=128, max_errors=6,
                       executor=Executor(workers=2))
    key = [(d.code, d.path, d.line, d.column, d.message) for d in one.diagnostics]
    assert key == [(d.code, d.path, d.line, d.column, d.message) for d in many.diagnostics]
    assert [d.code for d in one.diagnostics].count("PSL422") == 1 and [d.code for d in one.errors] == ["PSL407"] * 6


def test_a_damaged_spill_is_read_again(data, tmp_path, capsys):
    """A spill record cut after an interrupted run (the state says the spill is done) is
    noticed by the batch that reads it, and the run starts over: same files as a clean run."""
    clean, out = tmp_path / "clean", tmp_path / "out"
    assert main(["infer", PAPER, "--data", str(data), "-o", str(clean), "-q", "--stream"]) == 0
    state = out / stream_run.STATE
    calls = []
    real = stream_run.run_batch

    def stop_after_spill(job, batch):
        if not calls:
            calls.append(batch)
            rec = min(job.store.rglob("*.rec"))
            rec.write_bytes(rec.read_bytes()[:-3])
            raise KeyboardInterrupt
        return real(job, batch)

    stream_run.run_batch = stop_after_spill
    try:
        with pytest.raises(KeyboardInterrupt):
            stream_run.stream_infer(load_model(), str(data), out, detect(load_model())[0],
                                    config=stream_run.StreamConfig(executor=Executor(workers=1)))
    finally:
        stream_run.run_batch = real
    assert (state / "spilled.json").is_file()
    said = []
    stream_run.stream_infer(load_model(), str(data), out, detect(load_model())[0],
                            config=stream_run.StreamConfig(executor=Executor(workers=1)), progress=said.append)
    assert any("spill is damaged" in s for s in said)
    for name in ("ISTYPE.tsv",):
        assert (out / name).read_bytes() == (clean / name).read_bytes()


def load_model():
    from pslc.api import load

    return load(PAPER)


def test_ranges_cover_the_file_and_start_on_their_lines(tmp_path):
    from pslc.stream.spill import plan_ranges

    p = tmp_path / "p_obs.tsv"
    text = TEXT.encode() * 20
    p.write_bytes(text)
    ranges = plan_ranges(str(p), 0, 100, 64)
    assert len(ranges) > 5 and ranges[0].start == 0 and ranges[-1].end == len(text)
    assert all(a.end == b.start for a, b in itertools.pairwise(ranges))
    for r in ranges:
        assert text[r.end - 1:r.end] == b"\n"  # cut after a newline
        before = text[:r.start].replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        assert r.line == before.count(b"\n") + 1
        assert (r.head is None) == (r.number == 0) and r.head in (None, b"a\tb\t0.5")
    long_first = b"x" * 300 + b"\ty\t1\n" + b"a\tb\t0.5\n" * 100
    p.write_bytes(long_first)
    ranges = plan_ranges(str(p), 0, 100, 64)  # a first line longer than a chunk: read whole, as one reader reads it
    assert len(ranges) > 1 and {r.head for r in ranges[1:]} == {b"x" * 300 + b"\ty\t1"}


def test_a_range_reads_the_chunks_of_the_whole_file(tmp_path):
    """Ranges start where a chunk of the whole file ends and read the same chunks from there
    (blocks at the file's multiples of the chunk size), so every chunk parses alike and the
    spill does not depend on how the file is cut (nor on the number of workers)."""
    from pslc.stream.spill import plan_ranges, read_chunks

    p = tmp_path / "p_obs.tsv"
    p.write_bytes(TEXT.encode() * 30)
    whole = list(read_chunks(str(p), 50))
    for size in (60, 130, 400):
        parts = [c for r in plan_ranges(str(p), 0, size, 50) for c in read_chunks(str(p), 50, r.start, r.end, r.line)]
        assert parts == whole


def test_the_output_is_the_same_on_one_worker_and_on_two_with_many_ranges(data, tmp_path):
    """The whole streamed run, spill in many ranges on two workers against one range on one
    worker: the same batches, byte-identical prediction files, the same objective bits."""
    from pslc.api import load
    from pslc.stream.run import StreamConfig, stream_infer

    model = load(PAPER)
    part, _ = detect(model)
    outs = []
    for k, (workers, ranges) in enumerate([(1, None), (2, 300)]):
        out = tmp_path / f"o{k}"
        cfg = StreamConfig(batch_bytes=3000, chunk_bytes=256, range_bytes=ranges, executor=Executor(workers=workers))
        outs.append((out, stream_infer(model, data, out, part, config=cfg)))
    (a, sa), (b, sb) = outs
    assert sa["stream"]["batches"] == sb["stream"]["batches"] > 2
    assert (a / "ISTYPE.tsv").read_bytes() == (b / "ISTYPE.tsv").read_bytes()
    assert sa["objective"] == sb["objective"]
