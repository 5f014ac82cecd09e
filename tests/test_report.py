"""report.html: self-contained, correct content, and working in a real browser (headless Chromium)."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from panav.cli import main

ARTIFACTS = Path(__file__).resolve().parents[1] / ".test-artifacts"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def planned(small_mapdir, tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "plan"
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--instruction",
                 "send a classified file", "--selector", "privacy-path", "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def evaluated(small_mapdir, tmp_path_factory):
    d = tmp_path_factory.mktemp("rep-ev")
    eps = d / "e.json"
    eps.write_text(json.dumps({"episodes": [
        {"area": str(small_mapdir), "start": "office_1", "goal": "WC_1", "instruction": "send medicine"},
        {"area": str(small_mapdir), "start": "office_1", "goal": "conferenceRoom_1", "instruction": "a file"}]}))
    out = d / "ev"
    assert main(["-q", "evaluate", "--episodes", str(eps), "-o", str(out), "--selectors",
                 "shortest,privacy,privacy-path"]) == 0
    return out


def _data(html_text: str) -> dict:
    m = re.search(r'<script id="panav-data" type="application/json">(.*?)</script>', html_text, re.S)
    return json.loads(m.group(1))


def test_the_plan_report_is_one_self_contained_file(planned):
    text = (planned / "report.html").read_text()
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", text)  # nothing from the network
    assert "http://" not in text.replace("http://www.w3.org/2000/svg", "") and "https://" not in text
    d = _data(text)
    plan = json.loads((planned / "plan.json").read_text())
    ep = d["episodes"][0]
    assert [c["id"] for c in ep["candidates"]] == [c["id"] for c in plan["candidates"]]
    assert ep["selected"] == plan["selected"] and ep["candidates"][-1]["kind"] == "privacy-path"
    area = d["areas"][ep["area"]]
    assert {L["id"] for L in area["layers"]} == {"top", "rooms", "trav"} and ep["field"]["name"].startswith("exposure")
    assert all(L["src"].startswith("data:image/") for L in area["layers"])
    grid = area["room_grid"]
    assert len(__import__("base64").b64decode(grid["data"])) == 2 * grid["rows"] * grid["cols"]


def test_panav_report_rewrites_and_refuses_other_folders(planned, tmp_path, capsys):
    before = (planned / "report.html").read_text()
    (planned / "report.html").unlink()
    assert main(["report", str(planned)]) == 0
    assert (planned / "report.html").read_text() == before
    assert main(["report", str(tmp_path)]) == 2
    assert "not a plan or an evaluation" in capsys.readouterr().err


def test_the_evaluation_report_has_the_table_and_links_to_each_episode(evaluated):
    text = (evaluated / "report.html").read_text()
    d = _data(text)
    res = json.loads((evaluated / "results.json").read_text())
    assert d["methods"] == res["methods"] and d["summary"] == res["summary"]
    assert len(d["episodes"]) == 2 and all(ep["pareto"].startswith("data:image/png") for ep in d["episodes"])
    assert all(ep["field"]["name"].startswith("risk") for ep in d["episodes"])
    assert set(d["choice_lines"]) == set(res["summary"]["areas"])


def _marker_visible(img: np.ndarray, rgb, *, min_px: int = 12) -> bool:
    return int((np.abs(img.astype(int) - np.array(rgb)).sum(axis=2) < 30).sum()) >= min_px


def test_no_candidate_picture_hides_its_start_or_goal(evaluated, planned):
    from panav.render import GOAL_RGB, START_RGB

    pictures = sorted(evaluated.glob("episodes/*/candidate_*.png")) + sorted(planned.glob("candidate_*.png"))
    assert len(pictures) >= 4
    for p in pictures:
        img = np.asarray(Image.open(p).convert("RGB"))
        # the header strip is white with black text: the id never covers the map
        band = img[: max(20, img.shape[0] // 40)]
        assert (band.reshape(-1, 3) > 240).all(axis=1).mean() > 0.85, p
        assert _marker_visible(img, START_RGB) and _marker_visible(img, GOAL_RGB), p


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_the_report_works_in_a_real_browser(planned, evaluated):
    pw = pytest.importorskip("playwright.sync_api")
    expect = pw.expect
    ARTIFACTS.mkdir(exist_ok=True)
    args = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync"]
    with pw.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=args)
        try:
            for folder, shot in ((planned, "report_plan.png"), (evaluated, "report_evaluation.png")):
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                errors, requests = [], []
                page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.on("request", lambda r: requests.append(r.url))
                page.goto((folder / "report.html").resolve().as_uri())
                expect(page.locator("[data-testid=map] svg").first).to_be_visible()
                expect(page.locator("[data-route='path_0']").first).to_be_visible()
                assert not errors, errors
                assert all(u.startswith(("file:", "data:")) for u in requests), requests  # nothing from the network
                # a candidate's toggle hides its overlay, and shows it again
                route = page.locator("[data-route='path_0']").first
                page.locator("[data-route-toggle='path_0']").first.uncheck()
                expect(route).to_be_hidden()
                page.locator("[data-route-toggle='path_0']").first.check()
                expect(route).to_be_visible()
                # the price slider: 0 % keeps the shortest, all the way the least exposed candidate
                slider = page.locator("[data-testid=price-slider]").first
                out = page.locator("[data-testid=price-out]").first
                d = _data((folder / "report.html").read_text())
                all_c = d["episodes"][0]["candidates"]
                key = "p_risk" if any(c["p_risk"] is not None for c in all_c) else "exposure"  # an evaluation: P_risk
                cands = [c for c in all_c if c[key] is not None]
                slider.fill("0")
                shortest = min(cands, key=lambda c: (c["length_m"], c[key]))
                expect(out).to_have_attribute("data-path", f"path_{shortest['id']}")
                slider.fill(slider.get_attribute("max"))
                least = min(cands, key=lambda c: (c[key], c["length_m"]))
                expect(out).to_have_attribute("data-path", f"path_{least['id']}")
                expect(out).to_contain_text("% longer")
                # a layer switches on
                page.locator("[data-layer-toggle='rooms']").first.check()
                expect(page.locator("image[data-layer='rooms']").first).to_be_visible()
                # the pointer reads map-frame metres and the room under it
                box = page.locator("[data-testid=map]").first.bounding_box()
                page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                expect(page.locator("[data-testid=status]").first).to_contain_text("x = ")
                status = page.locator("[data-testid=status]").first.text_content()
                m = re.search(r"x = (-?\d+\.\d+) m, y = (-?\d+\.\d+) m", status)
                assert m, status
                d = _data((folder / "report.html").read_text())
                x0, y0, x1, y1 = next(iter(d["areas"].values()))["extent"]
                assert x0 <= float(m.group(1)) <= x1 and y0 <= float(m.group(2)) <= y1
                # zooming in shrinks the scale bar's length
                before = page.locator("[data-testid=scalebar]").first.text_content()
                for _ in range(6):
                    page.mouse.wheel(0, -300)
                expect(page.locator("[data-testid=scalebar]").first).not_to_have_text(before)
                page.screenshot(path=str(ARTIFACTS / shot))
                assert not errors, errors
                page.close()
        finally:
            browser.close()
    assert (ARTIFACTS / "report_plan.png").stat().st_size > 10_000


def test_user_text_is_never_markup(small_mapdir, tmp_path):
    """An instruction with HTML in it stays text: inside the JSON, and never closes the script element."""
    out = tmp_path / "p"
    evil = "</script><img src=x onerror=alert(1)> send a file"
    assert main(["-q", "plan", str(small_mapdir), "--start", "office_1", "--goal", "WC_1", "--instruction", evil,
                 "-o", str(out)]) == 0
    text = (out / "report.html").read_text()
    assert "<img src=x" not in text
    assert _data(text)["episodes"][0]["instruction"] == evil


def test_the_rooms_and_traversability_layers_keep_their_exact_colours(small_maps):
    import base64
    import io

    from scipy import ndimage

    from panav import render, report

    layers = {L["id"]: L for L in report.area_data(small_maps)["layers"]}

    def rgba(layer_id):
        im = Image.open(io.BytesIO(base64.b64decode(layers[layer_id]["src"].split(",", 1)[1])))
        assert im.mode == "P"
        return np.asarray(im.convert("RGBA")).astype(int)

    rooms, trav = rgba("rooms"), rgba("trav")
    H, W = small_maps.room_id.shape
    k = rooms.shape[1] / W  # [px per cell]
    pal = render.room_palette(len(small_maps.rooms)).astype(int)
    for r in small_maps.rooms:  # each room's deepest cell: its own colour at alpha 150, never a blend
        depth = ndimage.distance_transform_edt(small_maps.room_id == r.id)
        y, x = np.unravel_index(depth.argmax(), depth.shape)
        assert list(rooms[int(y * k), int(x * k)]) == [*pal[r.id], 150], r.name
    assert set(np.unique(rooms[..., 3])) <= {0, 150}
    assert {tuple(v) for v in np.unique(trav.reshape(-1, 4), axis=0)} <= {(40, 40, 40, 170), (255, 255, 255, 170)}
