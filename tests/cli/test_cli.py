"""The command line: commands, JSON output, and one-line errors with exit codes."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from panav.cli import main
from panav.errors import ExitStatus


def run(capsys, *args):
    code = main(list(args))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_help_lists_the_commands(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0
    for cmd in ("synth", "build", "info"):
        assert cmd in out


def test_synth_build_info(tmp_path, capsys):
    code, out, err = run(capsys, "synth", str(tmp_path / "ds"), "--seed", "3", "--preset", "small", "--json")
    assert code == 0, err
    written = json.loads(out)
    assert written["rooms"] >= 8 and (tmp_path / "ds" / "truth.json").is_file()
    code, out, err = run(capsys, "build", written["s3dis"], "-o", str(tmp_path / "map"))
    assert code == 0, err
    assert "rooms" in out and "grid" in out
    code, out, _ = run(capsys, "info", str(tmp_path / "map"), "--json")
    assert code == 0
    scene = json.loads(out)
    assert scene["grid"]["resolution"] == 0.02 and len(scene["rooms"]) == written["rooms"]
    code, out, _ = run(capsys, "info", str(tmp_path / "map"))
    assert code == 0 and "floor" in out


def test_build_a_ply_scan_with_rooms(small_dataset, tmp_path, capsys):
    code, out, err = run(capsys, "build", small_dataset["ply"], "--rooms", small_dataset["rooms_file"],
                         "-o", str(tmp_path / "scanmap"), "--resolution", "0.05")
    assert code == 0, err
    assert (tmp_path / "scanmap" / "maps.npz").is_file()


@pytest.mark.parametrize("args,needle", [
    (["build", "/no/such/dir", "-o", "X"], "no such file"),
    (["build", "SRC", "-o", "X", "--resolution", "0"], "--resolution must be a finite number"),
    (["build", "SRC", "-o", "X", "--resolution", "-1"], "--resolution must be a finite number"),
    (["build", "SRC", "-o", "X", "--resolution", "nan"], "--resolution"),
    (["build", "SRC", "-o", "X", "--ceiling-cut", "nan"], "--ceiling-cut"),
    (["build", "SRC", "-o", "X", "--close-holes", "nan"], "--close-holes"),
    (["build", "SRC", "-o", "X", "--close-holes", "-1"], "--close-holes"),
    (["build", "SRC", "-o", "X", "--door-gap", "-1"], "--door-gap"),
    (["build", "SRC", "-o", "X", "--door-gap", "nan"], "--door-gap"),
    (["build", "SRC", "-o", "X", "--room-tolerance", "-5"], "--room-tolerance"),
    (["build", "SRC", "-o", "X", "--room-tolerance", "nan"], "--room-tolerance"),
    (["build", "SRC", "-o", "X", "--obstacle-band", "nan,2"], "--obstacle-band"),
    (["build", "SRC", "-o", "X", "--format", "xyz"], "unknown format"),
    (["build", "SRC", "-o", "X", "--obstacle-band", "1.8"], "--obstacle-band"),
    (["info", "NOTAMAP"], "not a panav map folder"),
    (["synth", "X", "--preset", "huge"], "unknown preset"),
])
def test_user_mistakes_give_one_line_and_exit_2(small_dataset, tmp_path, capsys, args, needle):
    args = [a.replace("SRC", small_dataset["s3dis"]).replace("X", str(tmp_path / "x"))
            .replace("NOTAMAP", str(tmp_path)) for a in args]
    code, out, err = run(capsys, *args)
    assert code == ExitStatus.BAD_INPUT
    assert needle in err and "Traceback" not in err
    assert err.strip().splitlines()[0].startswith("error:")
    assert not (tmp_path / "x").exists()  # nothing half-written


def test_empty_area_and_unknown_scan_suffix(tmp_path, capsys):
    (tmp_path / "Area_7").mkdir()
    code, _, err = run(capsys, "build", str(tmp_path / "Area_7"), "-o", str(tmp_path / "m"))
    assert code == 2 and "no S3DIS rooms" in err
    (tmp_path / "cloud.xyz").write_text("1 2 3\n")
    code, _, err = run(capsys, "build", str(tmp_path / "cloud.xyz"), "-o", str(tmp_path / "m"))
    assert code == 2 and "hint:" in err


def test_debug_shows_the_traceback(tmp_path, capsys):
    code, _, err = run(capsys, "--debug", "info", str(tmp_path))
    assert code == 2 and "Traceback" in err


def test_usage_error_exit_code(capsys):
    code, _, err = run(capsys, "build")
    assert code == 2 and "Missing argument" in err


def test_console_script_and_module_entry_point(tmp_path):
    r = subprocess.run([sys.executable, "-m", "panav", "info", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") <= 3 and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "panav", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("panav ")


@pytest.mark.parametrize("args,status", [(["--version"], 0), (["info", "NO_SUCH_FOLDER"], 2)])
def test_the_console_script_leaves_fast_with_its_status_and_nothing_lost(tmp_path, args, status):
    """The entry point skips the interpreter's teardown: what was printed, the atexit handlers and a thread still
    running must all survive it."""
    code = "\n".join([
        "THREAD = True",
        "import atexit, sys, threading, time",
        "from pathlib import Path",
        f"out = Path({str(tmp_path)!r})",
        "atexit.register(lambda: (out / 'atexit').write_text('ran'))",
        "if THREAD: threading.Thread(target=lambda: (time.sleep(0.3), (out / 'thread').write_text('done'))).start()",
        "print('x' * 300_000)",  # more than a pipe's buffer
        "print('last line')",  # still in the stream's buffer when main returns
        f"sys.argv = ['panav', *{args!r}]",
        "from panav.cli import entry",
        "entry()"])
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # the streams buffered, as for users
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == status
    assert r.stdout.count("x") == 300_000 and (status or "panav " in r.stdout)
    assert (tmp_path / "atexit").read_text() == "ran" and (tmp_path / "thread").read_text() == "done"
    code = code.replace("THREAD = True", "THREAD = False")  # no thread: the fast path itself
    (tmp_path / "atexit").unlink()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == status and r.stdout.count("x") == 300_000 and "last line" in r.stdout
    assert (tmp_path / "atexit").read_text() == "ran"
    assert status == 0 or "not a panav map folder" in r.stderr


def test_brackets_in_paths_and_units_in_help_survive(tmp_path, capsys):
    weird = tmp_path / "we[ird]"
    weird.mkdir()
    code, _, err = run(capsys, "info", str(weird))
    assert code == 2 and "we[ird]" in err
    code, out, _ = run(capsys, "build", "--help")
    assert code == 0 and "Cell side [m]" in out


@pytest.mark.parametrize("args,needle", [
    (["plan", "MAP", "--start", "office_1", "--goal", "WC_1", "-o", "X", "--centre-weight", "nan"], "--centre-weight"),
    (["plan", "MAP", "--start", "office_1", "--goal", "WC_1", "-o", "X", "--robot-radius", "inf"], "--robot-radius"),
    (["plan", "MAP", "--start", "office_1", "--goal", "WC_1", "-o", "X", "--k", "0"], "--k"),
    (["export", "nav2", "MAP", "-o", "X", "--align", "nan,0,0"], "--align"),
    (["export", "nav2", "MAP", "-o", "X", "--align", "inf,0,0"], "--align"),
    (["align", "MAP", "--pair", "nan,0:1,1", "--pair", "1,1:2,2"], "--pair"),
])
def test_bad_values_name_their_option_and_exit_2(small_mapdir, tmp_path, capsys, args, needle):
    args = [a.replace("MAP", str(small_mapdir)).replace("X", str(tmp_path / "x")) for a in args]
    code, out, err = run(capsys, *args)
    assert code == ExitStatus.BAD_INPUT, err
    assert needle in err and "internal error" not in err
    assert not (tmp_path / "x").exists()


def test_evaluate_refuses_unknown_sensitive_types(small_mapdir, tmp_path, capsys):
    import json

    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    for extra, needle in ((["--sensitive", "spaceship"], "--sensitive"), (["--sigma-d", "nan"], "--sigma-d")):
        code, _, err = run(capsys, "evaluate", "--episodes", str(eps), "-o", str(tmp_path / "ev"), *extra)
        assert code == ExitStatus.BAD_INPUT and needle in err


@pytest.mark.parametrize("rooms,needle", [
    ("rooms: [{name: null, type: office, polygon: [[0,0],[1,0],[1,1]]}]", "needs a name"),
    ("rooms: [{name: office_1, polygon: [[0,0],[1e308,0],[1,1]]}]", "finite metres"),
    ("rooms: [{name: office_1, polygon: [[0,0],[1,0],[2,0]]}]", "no area"),
    ("rooms: [{name: office_1, polygon: [[0,0],[1,1],[1,0],[0,1]]}]", "cross"),
    ("rooms: [{name: office_1, polygon: [[0,0],[1,0],[1,1]]}, {name: office_2, polygon: [[1,0],[1,1],[0,0]]}]", "same polygon"),
])
def test_rooms_files_are_validated(small_dataset, tmp_path, capsys, rooms, needle):
    f = tmp_path / "rooms.yaml"
    f.write_text(rooms + "\n")
    code, _, err = run(capsys, "build", small_dataset["ply"], "--rooms", str(f), "-o", str(tmp_path / "m"))
    assert code == ExitStatus.BAD_INPUT and needle in err and "internal error" not in err
