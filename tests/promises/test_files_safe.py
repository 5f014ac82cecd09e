"""Promise: your files are safe. Nothing of the user's is deleted or overwritten: only folders and files that
panav's own marker says it wrote are replaced or cleaned (the adversarial run of issue 21, items 1-6, 22, 23)."""
from __future__ import annotations

import json

import pytest

from panav.cli import main


def plan(capsys, mapdir, out, *extra):
    code = main(["-q", "plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(out), *extra])
    return code, capsys.readouterr().err


def test_a_users_dot_old_or_tmp_folder_beside_the_target_is_never_touched(small_mapdir, tmp_path, capsys):
    old = tmp_path / ".results.old"
    old.mkdir()
    (old / "important.txt").write_text("x")
    tmp = tmp_path / ".results.draft.tmp"
    tmp.mkdir()
    (tmp / "notes.txt").write_text("y")
    code, err = plan(capsys, small_mapdir, tmp_path / "results")
    assert code == 0, err
    assert (old / "important.txt").read_text() == "x" and (tmp / "notes.txt").read_text() == "y"
    assert json.loads((tmp_path / "results" / "plan.json").read_text())["version"] == 2  # not the user's .old
    code, err = plan(capsys, small_mapdir, tmp_path / "results")  # and again, with the target there
    assert code == 0 and (old / "important.txt").exists() and (tmp / "notes.txt").exists()


def test_a_hand_made_marker_does_not_make_a_folder_panavs(small_mapdir, tmp_path, capsys):
    fh = tmp_path / "fh"
    (fh / "Documents").mkdir(parents=True)
    (fh / "Documents" / "thesis.txt").write_text("years of work")
    (fh / ".panav-output").touch()
    code, err = plan(capsys, small_mapdir, fh)
    assert code == 2 and "did not write" in err and (fh / "Documents" / "thesis.txt").read_text() == "years of work"
    (fh / ".panav-output").write_text('{"tool": "panav", "kind": "plan"}')  # a 0.1-style marker, forged
    code, err = plan(capsys, small_mapdir, fh)
    assert code == 2 and "Documents/thesis.txt" in err and (fh / "Documents" / "thesis.txt").exists()


def test_a_users_note_in_a_plan_folder_and_another_kind_are_refused(small_mapdir, tmp_path, capsys):
    out = tmp_path / "p"
    assert plan(capsys, small_mapdir, out)[0] == 0
    (out / "notes.txt").write_text("my notes")
    code, err = plan(capsys, small_mapdir, out)
    assert code == 2 and "notes.txt" in err and (out / "notes.txt").read_text() == "my notes"
    m2 = tmp_path / "m2"  # plan -o onto another kind of panav output (a Nav2 export): refused
    assert main(["-q", "export", "nav2", str(small_mapdir), "-o", str(m2)]) == 0
    capsys.readouterr()
    code, err = plan(capsys, small_mapdir, m2)
    assert code == 2 and "Nav2 export" in err and (m2 / "map.yaml").is_file()


def test_evaluate_force_keeps_the_users_files_and_a_later_run_refuses(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "mine.txt").write_text("mine")
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(mine), "--selectors", "shortest"]) == 2
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(mine), "--selectors", "shortest", "--force"]) == 0
    err = capsys.readouterr().err
    assert "stay yours" in err and (mine / "mine.txt").read_text() == "mine" and (mine / "results.json").is_file()
    code, err = plan(capsys, small_mapdir, mine)
    assert code == 2 and "mine.txt" in err and (mine / "mine.txt").read_text() == "mine"
    clash = tmp_path / "clash"
    clash.mkdir()
    (clash / "results.json").write_text("my results")  # a name the evaluation writes: refused even with --force
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(clash), "--selectors", "shortest", "--force"]) == 2
    assert (clash / "results.json").read_text() == "my results"


def test_rerunning_synth_keeps_the_maps_built_inside_its_folder(tmp_path, capsys):
    data = tmp_path / "data"
    assert main(["-q", "synth", str(data), "--seed", "1"]) == 0
    (data / "maps").mkdir()
    (data / "maps" / "mine.txt").write_text("a map folder of the README's layout")
    assert main(["-q", "synth", str(data), "--seed", "2"]) == 2
    assert "maps/mine.txt" in capsys.readouterr().err and (data / "maps" / "mine.txt").exists()


def test_every_file_a_command_reads_is_an_input(small_mapdir, tmp_path, capsys):
    out = tmp_path / "d"
    assert plan(capsys, small_mapdir, out)[0] == 0
    cfg = out / "panav.toml"
    cfg.write_text("[vlm]\nvotes = 3\n")
    code, err = plan(capsys, small_mapdir, out, "--config", str(cfg))
    assert code == 2 and "input" in err and cfg.read_text() == "[vlm]\nvotes = 3\n"
    prompt = out / "prompt.txt"
    prompt.write_text("be discreet")
    code, _ = plan(capsys, small_mapdir, out, "--prompt", str(prompt), "--force")
    assert code == 2 and prompt.read_text() == "be discreet"


def test_report_never_overwrites_a_users_report(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.json").write_text(json.dumps({"episodes": [], "summary": {"areas": {}}, "methods": []}))
    (mine / "report.html").write_text("<p>my report</p>")
    assert main(["report", str(mine)]) == 2
    assert (mine / "report.html").read_text() == "<p>my report</p>" and "did not write" in capsys.readouterr().err


def test_two_evaluations_into_one_folder_take_turns(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"},
                                            {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    import subprocess
    import sys

    out = tmp_path / "ev"
    runs = [subprocess.Popen([sys.executable, "-m", "panav", "-q", "evaluate", "--episodes", str(eps), "-o", str(out),
                              "--selectors", s], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for s in ("shortest", "shortest,privacy")]
    errs = [p.communicate(timeout=240)[1] for p in runs]
    assert [p.returncode for p in runs] == [0, 0], errs
    res = json.loads((out / "results.json").read_text())
    for e in res["episodes"]:  # whichever ran last, its results and its episodes agree
        ep_plan = json.loads((out / e["plan"]).read_text())
        assert set(ep_plan["evaluation"]["selections"]) == set(res["methods"]) - {"astar", "oracle"}


def test_a_damaged_episode_is_computed_again(small_mapdir, tmp_path, capsys):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    out = tmp_path / "ev"
    args = ["-q", "evaluate", "--episodes", str(eps), "-o", str(out), "--selectors", "shortest"]
    assert main(args) == 0
    plan_json = next((out / "episodes").glob("*/plan.json"))
    plan_json.write_text(plan_json.read_text()[:100])  # truncated
    assert main(args) == 0, capsys.readouterr().err
    assert json.loads(plan_json.read_text())["version"] == 2
    assert main(["report", str(out)]) == 0


@pytest.mark.parametrize("bad", ["loop", "mount"])
def test_a_symlink_loop_or_a_mount_point_is_refused_before_any_work(small_mapdir, tmp_path, capsys, bad):
    if bad == "loop":
        target = tmp_path / "loop"
        target.symlink_to(target)
    else:
        target = "/proc" if __import__("os").path.ismount("/proc") else pytest.skip("no mount point to try")
    code, err = plan(capsys, small_mapdir, target)
    assert code == 2 and "internal error" not in err


def test_the_cache_stays_under_its_cap_after_a_build_and_after_vlm_answers(small_dataset, small_mapdir, tmp_path,
                                                                           capsys, monkeypatch, vlm_server):
    from panav._io import cache_stats

    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("PANAV_CACHE_MAX", "1")
    assert main(["-q", "build", small_dataset["s3dis"], "-o", str(tmp_path / "m")]) == 0
    assert cache_stats()["bytes"] <= 1
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(tmp_path / "p"),
                 "--selector", "vlm", "--vlm-model", "m", "--vlm-base-url", vlm_server.url]) == 0
    capsys.readouterr()
    assert len(vlm_server.requests) == 5 and cache_stats()["bytes"] <= 1


def test_a_labelled_map_is_still_panavs_and_the_demo_reruns(tmp_path, capsys):
    """What panav writes into its own folders later (labels.json) joins the manifest; the demo's second run
    removes only the map bundles its first run built (their markers say so)."""
    from panav._io import add_to_manifest, foreign_files, remove_panav_output, write_marker

    m = tmp_path / "m"
    m.mkdir()
    (m / "scene.json").write_text("{}")
    write_marker(m, "map bundle")
    (m / "labels.json").write_text("{}")
    assert foreign_files(m) == ["labels.json"]
    add_to_manifest(m, ["labels.json"])
    assert foreign_files(m) == []
    (m / "mine.txt").write_text("mine")
    assert remove_panav_output(m, "map bundle") is False and (m / "mine.txt").exists()
    (m / "mine.txt").unlink()
    assert remove_panav_output(m, "plan") is False and remove_panav_output(m, "map bundle") is True
    assert not m.exists()


def test_the_output_check_waits_for_a_panav_run_writing_into_the_folder(tmp_path):
    """A second run's check of -o sees the first run's folder whole: while the first holds the folder's lock (its
    marker half-written: a temporary file, no marker yet), the check waits instead of calling the folder the user's."""
    import threading

    from panav._io import check_output_dir, folder_lock, write_marker

    out = tmp_path / "ev"
    out.mkdir()
    half = out / ".marker.tmp"
    half.write_text("")
    seen = []
    with folder_lock(out):
        check = threading.Thread(target=lambda: seen.append(check_output_dir(out, kind="evaluation", replaces=False)))
        check.start()
        check.join(0.5)
        assert check.is_alive() and not seen  # it waits for the writer
        half.unlink()
        write_marker(out, "evaluation")
    check.join(10)
    assert seen == [True]


# --- round 4 (issue 29, items 1-6 and 14) -------------------------------------------------------------------


@pytest.mark.parametrize("area", ["/elsewhere", "../outside", "a/b", "..", "Area 1"])
def test_synth_area_is_a_plain_name_never_a_path(tmp_path, cli, area):
    target = tmp_path / "elsewhere" / "office_1"
    target.mkdir(parents=True)
    (target / "office_1.txt").write_text("the user's")
    area = str(tmp_path / "elsewhere") if area == "/elsewhere" else area
    for fmt in ("s3dis", "mat"):
        code, _, err = cli("-q", "synth", tmp_path / "data", "--area", area, "--format", fmt)
        assert code == 2 and "--area" in err and len(err.strip().splitlines()) <= 2, err
    assert (target / "office_1.txt").read_text() == "the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere"]  # nothing written anywhere


def test_a_users_copy_of_a_panav_folder_beside_the_target_is_never_recovered(small_mapdir, tmp_path, capsys):
    """A backup the user made with cp -r (panav's marker inside) under the names panav's swap uses: no journal
    names it, so no run restores, swaps or removes it."""
    import shutil

    out = tmp_path / "results"
    assert plan(capsys, small_mapdir, out)[0] == 0
    old = tmp_path / ".results.old"
    bak = tmp_path / ".results.bak.tmp"
    for d in (old, bak):
        shutil.copytree(out, d)
        (d / "notes.txt").write_text("mine")
        (d / "mine").mkdir()
        (d / "mine" / "data.csv").write_text("1,2")
    shutil.rmtree(out)  # the target gone: a name-trusting recovery would "restore" .results.old onto it
    code, err = plan(capsys, small_mapdir, out)
    assert code == 0, err
    for d in (old, bak):
        assert (d / "notes.txt").read_text() == "mine" and (d / "mine" / "data.csv").read_text() == "1,2"
    assert not (out / "notes.txt").exists()


def _eval(cli, eps, out, *extra):
    return cli("-q", "evaluate", "--episodes", eps, "-o", out, "--selectors", "shortest", *extra)


def test_a_failed_episode_removes_only_what_it_wrote(small_mapdir, tmp_path, cli, monkeypatch):
    import panav.evaluation.harness as harness

    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "top.txt").write_text("mine")
    assert _eval(cli, eps, mine, "--force")[0] == 0
    ep, = (mine / "episodes").iterdir()
    (ep / "notes.txt").write_text("my notes")
    (ep / "mine").mkdir()
    (ep / "mine" / "data.csv").write_text("1,2")
    real = harness.run_episode

    def interrupted(*a, **k):  # the episode writes its files, then Ctrl-C
        real(*a, **k)
        raise KeyboardInterrupt

    monkeypatch.setattr(harness, "run_episode", interrupted)
    code, _, err = _eval(cli, eps, mine, "--force", "--no-resume")
    assert code == 130, err
    assert (ep / "notes.txt").read_text() == "my notes" and (ep / "mine" / "data.csv").read_text() == "1,2"
    assert (mine / "top.txt").read_text() == "mine"
    assert not (ep / "plan.json").exists()  # what the unfinished episode wrote is gone


def test_files_named_like_an_evaluations_are_not_panavs(small_mapdir, tmp_path, cli):
    eps = tmp_path / "e.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    ev = tmp_path / "E"
    assert _eval(cli, eps, ev)[0] == 0
    ep, = (ev / "episodes").iterdir()
    (ep / "my_sketch.png").write_bytes(b"mine")
    (ev / ".draft.tmp").write_text("mine")
    code, _, err = cli("-q", "plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "-o", ev, "--force")
    assert code == 2 and "my_sketch.png" in err
    assert (ep / "my_sketch.png").read_bytes() == b"mine" and (ev / ".draft.tmp").read_text() == "mine"
    code, _, err = _eval(cli, eps, ev)  # an evaluation again into its own folder: the user's files stay
    assert (ep / "my_sketch.png").read_bytes() == b"mine" and (ev / ".draft.tmp").read_text() == "mine"


def _copy_bundle(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_align_and_label_never_overwrite_a_users_picture_or_record(small_mapdir, tmp_path, cli):
    m = _copy_bundle(small_mapdir, tmp_path / "m")
    (m / "alignment.png").write_bytes(b"my picture")
    code, _, err = cli("-q", "align", m, "--to", tmp_path / "robot.yaml")
    assert code == 2 and "alignment.png" in err and "did not write" in err
    assert (m / "alignment.png").read_bytes() == b"my picture"
    assert "alignment.png" not in json.loads((m / ".panav-output").read_text())["files"]
    (m / "rooms.yaml").write_text("rooms: []\n")
    (m / "labels.json").write_text('{"mine": true}')
    code, _, err = cli("-q", "label", m, "--vlm-model", "m", "--vlm-base-url", "http://127.0.0.1:9/v1")
    assert code == 2 and "labels.json" in err and (m / "labels.json").read_text() == '{"mine": true}'


def test_an_output_that_appears_during_the_work_is_checked_again_at_the_swap(small_dataset, tmp_path, cli,
                                                                             monkeypatch):
    import panav.pipeline.build as build

    out = tmp_path / "CC2"
    real = build.build_bundle

    def meanwhile_the_user(*a, **k):  # the folder is made, with a file of the user's, while panav builds
        r = real(*a, **k)
        out.mkdir()
        (out / "notes.txt").write_text("mine")
        return r

    monkeypatch.setattr(build, "build_bundle", meanwhile_the_user)
    code, _, err = cli("-q", "build", small_dataset["s3dis"], "-o", out)
    assert code == 2 and "notes.txt" in err and (out / "notes.txt").read_text() == "mine"
    assert not list(tmp_path.glob(".CC2.*"))  # the new folder dropped, no leftover

    import shutil

    shutil.rmtree(out)

    def meanwhile_synth(*a, **k):  # another panav command writes another kind there meanwhile
        r = real(*a, **k)
        assert cli("-q", "synth", out, "--seed", "1")[0] == 0
        return r

    monkeypatch.setattr(build, "build_bundle", meanwhile_synth)
    code, _, err = cli("-q", "build", small_dataset["s3dis"], "-o", out)
    assert code == 2 and "synthetic dataset" in err
    assert json.loads((out / ".panav-output").read_text())["kind"] == "synthetic dataset"
    assert cli("-q", "build", small_dataset["s3dis"], "-o", out, "--force")[0] == 0  # --force: one kind for another


def test_a_temporary_left_by_a_killed_run_is_cleaned_and_the_folder_rebuilt(small_dataset, small_mapdir, tmp_path,
                                                                            cli):
    import subprocess
    import sys
    import textwrap

    m = _copy_bundle(small_mapdir, tmp_path / "m")
    script = textwrap.dedent(f"""
        import os
        from panav._io import atomic_path
        with atomic_path({str(m / 'scene.json')!r}) as tmp:
            tmp.write_text("half")
            os._exit(9)  # kill -9 while align writes scene.json
    """)
    assert subprocess.run([sys.executable, "-c", script]).returncode == 9
    left, = m.glob(".scene.json.*.tmp")
    mine = m / ".scene.json.mine.tmp"  # the same pattern, the user's: stays, and is named
    code, _, err = cli("-q", "build", small_dataset["s3dis"], "-o", m)
    assert code == 0, err
    assert not left.exists()
    mine.write_text("mine")
    code, _, err = cli("-q", "build", small_dataset["s3dis"], "-o", m)
    assert code == 2 and ".scene.json.mine.tmp" in err and mine.read_text() == "mine"


def test_a_manifest_entry_leading_out_of_its_folder_is_never_followed(tmp_path):
    """A marker (hand-made, or damaged) that lists ``../notes.txt`` or a path through a link: removing the output
    removes only its own files, and no empty folder of the user's."""
    from panav._io import write_marker
    from panav._journal import remove_owned

    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / "plan.json").write_text("{}")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "data.csv").write_text("mine")
    (tmp_path / "notes.txt").write_text("mine")
    (out / "link").symlink_to(elsewhere, target_is_directory=True)
    write_marker(out, "plan", files=["plan.json", "../notes.txt", "link/data.csv", str(tmp_path / "notes.txt")])
    assert not remove_owned(out)  # the link and the empty folder are not its own: the folder stays
    assert (tmp_path / "notes.txt").read_text() == "mine" and (elsewhere / "data.csv").read_text() == "mine"
    assert not (out / "plan.json").exists() and (out / "sub").is_dir() and (out / "link").is_symlink()
