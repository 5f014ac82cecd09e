"""A user's files are sacred: -o replaces only what panav wrote, atomically and recoverably."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from panav._io import MARKER, atomic_dir, check_output_dir, panav_kind
from panav.cli import main
from panav.errors import InputError


def run(capsys, *args):
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_build_refuses_a_folder_of_the_users_and_keeps_every_file(small_dataset, tmp_path, capsys):
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "thesis.tex").write_text("my thesis")
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", mine)
    assert code == 2 and "did not write" in err and "--force" in err and err.count("\n") <= 2  # error + hint
    assert (mine / "thesis.tex").read_text() == "my thesis"
    f = tmp_path / "notes.txt"
    f.write_text("x")
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", f, "--force")
    assert code == 2 and "not a folder" in err and f.read_text() == "x"


def test_build_never_replaces_its_own_source_even_with_force(small_dataset, capsys):
    src = Path(small_dataset["s3dis"])
    before = sorted(p.name for p in src.iterdir())
    for target in (src, src.parent):
        code, _, err = run(capsys, "build", src, "-o", target, "--force")
        assert code == 2 and "input" in err
    assert sorted(p.name for p in src.iterdir()) == before


def test_dot_and_parents_are_refused(small_dataset, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "build", small_dataset["s3dis"], "-o", ".")
    assert code == 2 and "current folder" in err
    assert not list(tmp_path.glob(".*.old"))


def test_export_refuses_the_map_bundle_and_replaces_its_own_output(small_mapdir, tmp_path, capsys):
    code, _, err = run(capsys, "export", "nav2", small_mapdir, "-o", small_mapdir)
    assert code == 2 and "input" in err
    assert (small_mapdir / "maps.npz").is_file()
    out = tmp_path / "nav2"
    assert run(capsys, "export", "nav2", small_mapdir, "-o", out)[0] == 0
    assert panav_kind(out) == "Nav2 export"
    assert run(capsys, "export", "nav2", small_mapdir, "-o", out)[0] == 0  # its own folder: replaced
    eps = tmp_path / "e.json"
    eps.write_text('{"episodes": [{"area": "%s", "start": "office_1", "goal": "WC_1"}]}' % small_mapdir)
    code, _, err = run(capsys, "evaluate", "--episodes", eps, "-o", out)  # another kind of panav output: refused
    assert code == 2 and "holds a panav Nav2 export, not an evaluation" in err and (out / "map.yaml").is_file()


def test_plan_is_written_whole_and_refuses_a_user_folder(small_mapdir, tmp_path, capsys):
    out = tmp_path / "p"
    args = ["plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", out]
    assert run(capsys, *args)[0] == 0
    assert panav_kind(out) == "plan" and (out / "plan.json").is_file()
    assert run(capsys, *args)[0] == 0  # its own folder, holding only what it wrote: replaced
    (out / "candidate_99.png").write_bytes(b"mine")  # a file panav did not write makes the folder not only panav's
    code, _, err = run(capsys, *args)
    assert code == 2 and "candidate_99.png" in err and (out / "candidate_99.png").read_bytes() == b"mine"
    user = tmp_path / "u"
    user.mkdir()
    (user / "keep.txt").write_text("k")
    assert run(capsys, *args[:-1], user)[0] == 2 and (user / "keep.txt").read_text() == "k"
    code, _, err = run(capsys, *args[:-1], user, "--force")  # replacing it would delete keep.txt: refused
    assert code == 2 and "even with --force" in err and (user / "keep.txt").read_text() == "k"


def test_empty_and_missing_folders_are_fine_and_unwritable_parents_are_refused(tmp_path, monkeypatch):
    assert check_output_dir(tmp_path / "new") is False
    (tmp_path / "empty").mkdir()
    assert check_output_dir(tmp_path / "empty") is True
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    # as root every folder is writable, so the kernel's answer is stood in for: ro/ denies writing
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == ro else real(p, mode))
    with pytest.raises(InputError, match="not writable"):
        check_output_dir(ro / "x" / "y")


def test_a_failing_write_leaves_the_old_folder(tmp_path):
    target = tmp_path / "out"
    with atomic_dir(target, kind="test") as t:
        (t / "a.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_dir(target, kind="test") as t:
            (t / "a.txt").write_text("new")
            raise RuntimeError("boom")
    assert (target / "a.txt").read_text() == "old" and json.loads((target / MARKER).read_text())["kind"] == "test"
    assert not list(tmp_path.glob(".out.*.tmp"))


def test_a_kill_between_the_renames_is_recovered_at_the_next_run(tmp_path, monkeypatch):
    """Force the two-rename fallback, die between the renames, then check the next run restores the bundle."""
    target = tmp_path / "out"
    with atomic_dir(target, kind="test") as t:
        (t / "a.txt").write_text("v1")
    script = textwrap.dedent(f"""
        import os, sys
        import panav._io as io
        io._EXCHANGE = None
        real = os.replace
        def dying(a, b):
            real(a, b)
            if str(b).endswith(".old"):
                os._exit(9)  # SIGKILL-like: no cleanup runs
        os.replace = dying
        with io.atomic_dir({str(target)!r}, kind="test") as t:
            (t / "a.txt").write_text("v2")
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True)
    assert r.returncode == 9
    old, = tmp_path.glob(".out.*.old")
    assert not target.exists() and (old / "a.txt").read_text() == "v1"
    assert panav_kind(target) is None
    with atomic_dir(target, kind="test") as t:  # the next run first restores (the journal says so), then swaps
        assert (target / "a.txt").read_text() == "v1"
        (t / "a.txt").write_text("v3")
    assert (target / "a.txt").read_text() == "v3"
    assert not list(tmp_path.glob(".out.*.old")) and not list(tmp_path.glob(".out.*.tmp"))


def test_stale_temporary_folders_of_killed_runs_are_cleaned(tmp_path):
    """A run killed while writing leaves its temporary folder; the next run removes it because panav's journal
    names it (its inode), while a folder of the same name pattern and a copied marker, made by the user, stays."""
    from panav._io import TEMPORARY, write_marker

    target = tmp_path / "out"
    script = textwrap.dedent(f"""
        import os
        import panav._io as io
        with io.atomic_dir({str(target)!r}, kind="test") as t:
            (t / "half.npz").write_bytes(b"x")
            os._exit(9)  # killed mid-write: no cleanup runs
    """)
    assert subprocess.run([sys.executable, "-c", script]).returncode == 9
    stale, = tmp_path.glob(".out.*.tmp")
    users = tmp_path / ".out.mine.tmp"  # the same name pattern and panav's marker, made by the user
    users.mkdir()
    (users / "thesis.txt").write_text("mine")
    write_marker(users, TEMPORARY, files=[], target="out")
    with atomic_dir(target, kind="test") as t:
        (t / "a.txt").write_text("v")
    assert not stale.exists() and (target / "a.txt").exists()
    assert (users / "thesis.txt").read_text() == "mine"


def test_concurrent_writers_to_one_target_queue_up(tmp_path):
    target = tmp_path / "out"
    script = textwrap.dedent(f"""
        import sys, time
        import panav._io as io
        with io.atomic_dir({str(target)!r}, kind="test") as t:
            time.sleep(0.3)
            (t / "who.txt").write_text(sys.argv[1])
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script, str(i)], stderr=subprocess.PIPE) for i in range(4)]
    errs = [p.communicate()[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    assert (target / "who.txt").read_text() in {"0", "1", "2", "3"}
    assert not list(tmp_path.glob(".out.*.tmp")) and not list(tmp_path.glob(".out.*.old"))


def test_synth_refuses_a_folder_of_the_users_and_writes_its_own_whole(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "truth.json").write_text("my own truth")
    code, _, err = run(capsys, "synth", mine)
    assert code == 2 and "did not write" in err and (mine / "truth.json").read_text() == "my own truth"
    out = tmp_path / "b"
    assert run(capsys, "synth", out, "--seed", "1")[0] == 0 and panav_kind(out) == "synthetic dataset"
    first = (out / "truth.json").read_text()
    assert run(capsys, "synth", out, "--seed", "2")[0] == 0  # its own folder: replaced whole
    assert (out / "truth.json").read_text() != first
