"""panav label against a real local OpenAI-compatible server: one crop per room, majority types written into
rooms.yaml with the reason, the user's own types kept, failures said, answers cached."""
from __future__ import annotations

import base64
import io
import json
import shutil
from pathlib import Path

import pytest
import yaml
from PIL import Image

from panav.cli import main
from panav.errors import ExitStatus

from .conftest import Reply


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "noconfig"))


@pytest.fixture
def mapdir(small_auto_mapdir, tmp_path):
    d = tmp_path / "map"
    shutil.copytree(small_auto_mapdir, d)
    return d


def typed(t: str, why: str = "desks and chairs by the window") -> Reply:
    return Reply("```json\n" + json.dumps({"observation": "two desks", "reasoning": why, "type": t}) + "\n```")


def rooms_of(d: Path) -> dict:
    return {r["name"]: r["type"] for r in yaml.safe_load((d / "rooms.yaml").read_text())["rooms"]}


def label(capsys, mapdir, server, *extra):
    code = main(["-q", "label", str(mapdir), "--vlm-base-url", server.url, "--vlm-model", "test-vlm", *map(str, extra)])
    return code, capsys.readouterr()


def test_every_room_gets_the_majority_type_with_its_reason(mapdir, vlm_server, capsys):
    before = rooms_of(mapdir)
    rooms = [n for n, t in before.items() if t != "hallway"]
    answers = ["office", "Office", "conference room", "office", "WC"]
    asked: dict[str, int] = {}

    def script(i, body):  # each room's k-th sample gets answers[k]: 3 of 5 say office
        room = body["messages"][1]["content"][0]["text"].split(":")[0]
        k = asked[room] = asked.get(room, -1) + 1
        return typed(answers[k % 5])

    vlm_server.script = script
    code, cap = label(capsys, mapdir, vlm_server)
    assert code == 0, cap.err
    after = rooms_of(mapdir)
    assert all(after[n] == "office" for n in rooms)
    assert all(after[n] == "hallway" for n, t in before.items() if t == "hallway")
    assert len(vlm_server.requests) == 5 * len(rooms)  # 5 samples per room, hallways never asked
    # one crop per request, a real picture; the prompt names the room and the types
    body = vlm_server.requests[0]["body"]
    parts = body["messages"][1]["content"]
    imgs = [p for p in parts if p["type"] == "image_url"]
    assert len(imgs) == 1
    pic = Image.open(io.BytesIO(base64.b64decode(imgs[0]["image_url"]["url"].split(",", 1)[1])))
    assert max(pic.size) == 768
    assert "conferenceRoom" in parts[0]["text"] and "m2" in parts[0]["text"]
    text = (mapdir / "rooms.yaml").read_text()
    assert "# panav label: office by test-vlm, 3/5 samples" in text and "desks and chairs" in text
    assert text.startswith("# panav: rooms and hallway segments found")  # the rest of the file kept
    scene = json.loads((mapdir / "scene.json").read_text())
    assert {r["name"]: r["type"] for r in scene["rooms"]} == after  # plan uses the labels without a rebuild
    rec = json.loads((mapdir / "labels.json").read_text())
    assert rec["model"] == "test-vlm" and len(rec["rooms"]) == len(rooms) and rec["rooms"][0]["tally"]
    # a second run replays the cache: no request
    n = len(vlm_server.requests)
    code, cap = label(capsys, mapdir, vlm_server)
    assert code == 0 and len(vlm_server.requests) == n


def test_a_type_the_user_set_is_kept_unless_relabel(mapdir, vlm_server, capsys):
    rooms = [n for n, t in rooms_of(mapdir).items() if t != "hallway"]
    p = mapdir / "rooms.yaml"
    mine = rooms[0]
    text = p.read_text().replace(f"- name: {mine}\n  type: room", f"- name: {mine}\n  # my note\n  type: lounge", 1)
    p.write_text(text)
    vlm_server.script = lambda i, body: typed("storage")
    code, cap = label(capsys, mapdir, vlm_server)
    assert code == 0, cap.err
    after = rooms_of(mapdir)
    assert after[mine] == "lounge" and "kept the types you set" in cap.out and mine in cap.out
    assert all(after[n] == "storage" for n in rooms[1:])
    assert "# my note" in p.read_text()
    # storage is now panav's own label: a later labelling may change it; the user's lounge needs --relabel
    vlm_server.script = lambda i, body: typed("copyRoom")
    code, cap = label(capsys, mapdir, vlm_server, "--room", ",".join(rooms[:2]), "--no-cache")
    assert code == 0
    after = rooms_of(mapdir)
    assert after[mine] == "lounge" and after[rooms[1]] == "copyRoom" and after[rooms[2]] == "storage"
    code, cap = label(capsys, mapdir, vlm_server, "--room", mine, "--relabel", "--no-cache")
    assert code == 0
    assert rooms_of(mapdir)[mine] == "copyRoom" and "was lounge, set by hand" in p.read_text()


def test_unreadable_answers_leave_types_unchanged_and_say_so(mapdir, vlm_server, capsys):
    rooms = [n for n, t in rooms_of(mapdir).items() if t != "hallway"]
    target = rooms[0]

    def script(i, body):
        txt = body["messages"][1]["content"][0]["text"]
        if f"Room {target}:" in txt:
            return Reply("I think it is a spaceship")  # never a valid type
        return typed("office")

    vlm_server.script = script
    code, cap = label(capsys, mapdir, vlm_server, "--vlm-retries", "0")
    assert code == 0
    assert rooms_of(mapdir)[target] == "room" and "no quorum" in cap.err and target in cap.err
    assert all(rooms_of(mapdir)[n] == "office" for n in rooms[1:])
    # when no room can be labelled at all: exit 4, nothing changed
    before = (mapdir / "rooms.yaml").read_text()
    vlm_server.script = lambda i, body: Reply(status=500)
    code, cap = label(capsys, mapdir, vlm_server, "--relabel", "--no-cache", "--vlm-retries", "0",
                      "--vlm-timeout", "2")
    assert code == ExitStatus.VLM_FAILURE and "no room could be labelled" in cap.err
    assert (mapdir / "rooms.yaml").read_text() == before


def test_label_needs_a_model_and_a_rooms_file(mapdir, small_mapdir, capsys):
    code = main(["label", str(mapdir)])
    assert code == ExitStatus.BAD_INPUT and "needs a model" in capsys.readouterr().err
    code = main(["label", str(small_mapdir), "--vlm-model", "x"])
    assert code == ExitStatus.BAD_INPUT and "has no rooms.yaml" in capsys.readouterr().err


def test_the_type_parser_matches_types_loosely_and_refuses_others():
    from panav.selection.labels import parse_room_type

    assert parse_room_type('{"type": "Conference Room", "reasoning": "a big table"}')[:2] == ("conferenceRoom", None)
    assert parse_room_type('sure ```json\n{"type": "toilet"}\n```')[0] == "WC"
    assert parse_room_type('{"type": "hallway"}')[0] is None
    assert parse_room_type('{"type": "bunker"}')[1].startswith("type 'bunker'")
    assert parse_room_type("")[1] == "empty answer"
    assert parse_room_type('{"kind": "office"}')[1] == "no type in the answer"


def test_a_hand_drawn_map_keeps_its_types_and_relabel_measures_the_room(small_dataset, tmp_path, vlm_server,
                                                                         capsys):
    import re

    d = tmp_path / "hand"
    assert main(["-q", "build", small_dataset["ply"], "--rooms", small_dataset["rooms_file"], "-o", str(d)]) == 0
    capsys.readouterr()
    vlm_server.script = lambda i, body: typed("storage")
    code, cap = label(capsys, d, vlm_server)
    assert code == 0 and not vlm_server.requests and "kept the types you set" in cap.out
    room = next(n for n, t in rooms_of(d).items() if t == "office")
    code, cap = label(capsys, d, vlm_server, "--relabel", "--room", room)
    assert code == 0 and len(vlm_server.requests) == 5 and rooms_of(d)[room] == "storage"
    text = vlm_server.requests[0]["body"]["messages"][1]["content"][0]["text"]
    width = float(re.search(r"about ([0-9.]+) m wide", text).group(1))
    assert 1.0 < width < 10.0


def test_a_config_profile_labels_with_its_own_server_and_key(mapdir, vlm_server, tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "panav.toml"
    cfg.write_text(f'[vlm.local]\nmodel = "room-vlm"\nbase_url = "{vlm_server.url}"\napi_key_env = "ROOM_KEY"\n'
                   'votes = 3\n')
    monkeypatch.setenv("ROOM_KEY", "sk-room-SECRET")
    vlm_server.script = lambda i, body: typed("WC")
    code = main(["-q", "label", str(mapdir), "--profile", "local", "--config", str(cfg)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    rooms = [n for n, t in rooms_of(mapdir).items() if t != "hallway"]
    assert len(vlm_server.requests) == 3 * len(rooms)  # the profile's 3 votes
    assert all(r["body"]["model"] == "room-vlm" for r in vlm_server.requests)
    auth = [next((v for k, v in r["headers"].items() if k.lower() == "authorization"), "") for r in vlm_server.requests]
    assert all(a == "Bearer sk-room-SECRET" for a in auth)  # the profile's own key variable
    assert all(rooms_of(mapdir)[n] == "WC" for n in rooms)
    files = "".join(p.read_text() for p in mapdir.iterdir() if p.suffix in (".json", ".yaml"))
    assert "sk-room-SECRET" not in files  # the key is never written
    code = main(["label", str(mapdir), "--profile", "nope", "--config", str(cfg)])
    assert code == ExitStatus.BAD_INPUT and "profiles: local" in capsys.readouterr().err
