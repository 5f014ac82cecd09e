"""panav.render: pictures as arrays and PNG bytes, drawn with matplotlib's Figure API (no pyplot)."""
from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from panav import render

PNG = b"\x89PNG\r\n\x1a\n"


def _pareto():
    return render.pareto_png([(0, 10.0, 3.0), (1, 12.0, 1.0), (2, 15.0, 2.0)], [0, 1],
                             {"astar": (9.0, 3.5), "oracle": (12.0, 1.0), "privacy": (12.0, 1.0)}, title="a -> b",
                             curve=[(10.0, 3.0, "λ=0"), (12.0, 1.0, "λ=4")])


def test_charts_are_png_and_the_same_from_many_threads():
    one = _pareto()
    assert one[:8] == PNG
    with ThreadPoolExecutor(4) as pool:  # pyplot's global state would race here; Figure objects do not
        many = list(pool.map(lambda _: _pareto(), range(8)))
    assert all(m == one for m in many)
    bars = render.bar_chart_png(["A", "B"], ["astar", "privacy"], {"A": {"astar": 2.0, "privacy": 1.0},
                                                                  "B": {"astar": 1.0, "privacy": 0.5}},
                                {"A": {"astar": 10, "privacy": 12}, "B": {"astar": 5, "privacy": 6}})
    assert bars[:8] == PNG


def test_drawing_never_imports_pyplot_nor_switches_the_backend():
    code = ("import matplotlib, sys; matplotlib.use('svg'); from panav import render; "
            "render.bar_chart_png(['A'], ['m'], {'A': {'m': 1.0}}, {'A': {'m': 1}}); "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["svg", "False"]


def test_fit_keeps_the_aspect_and_the_long_side():
    img = np.zeros((100, 300, 3), np.uint8)
    pil = render.fit(img, 150)
    assert pil.size == (150, 50)
    assert render.fit(img, 1000).size == (300, 100)  # never enlarged


def test_pareto_marks_the_detour_budget():
    from io import BytesIO

    import numpy as np
    from PIL import Image

    from panav import render

    pts = [(0, 38.0, 1200.0), (1, 61.0, 150.0)]
    marks = {"astar": (38.0, 1200.0), "oracle": (61.0, 150.0)}
    plain = np.asarray(Image.open(BytesIO(render.pareto_png(pts, [0, 1], marks))).convert("RGB")).astype(int)
    lined = np.asarray(Image.open(BytesIO(render.pareto_png(pts, [0, 1], marks, budget=(1.5, 57.0)))).convert("RGB"))
    green = (np.abs(lined.astype(int) - [31, 122, 77]).sum(axis=2) < 60)  # the budget line's colour
    assert plain.shape == lined.shape and green.sum() > 100
    assert (np.abs(plain - [31, 122, 77]).sum(axis=2) < 60).sum() < green.sum() / 10


def test_a_drawn_picture_as_a_palette_png_keeps_the_drawing_s_colours_and_is_close_elsewhere(small_maps):
    import io

    from PIL import Image

    H, W = small_maps.traversable.shape
    cells = np.column_stack([np.full(W // 2, H // 2), np.arange(W // 4, W // 4 + W // 2)])  # a line across the floor
    img = render.candidate_image(small_maps, cells, label="path_0")
    rgb = render.encode(img, "png")
    pal = render.encode(img, "png", palette=True)
    assert len(pal) < 0.6 * len(rgb)
    back = Image.open(io.BytesIO(pal))
    assert back.mode == "P"
    got = np.asarray(back.convert("RGB")).astype(int)
    assert got.shape == img.shape
    for ink in render.INK_RGB:  # every pixel of a drawing colour keeps it exactly
        where = (img == ink).all(axis=2)
        if where.any():
            assert (got[where] == ink).all(), ink
    assert np.abs(got - img.astype(int)).mean() < 4.0  # the top view's speckle: a few levels at most on average
    assert np.abs(got - img.astype(int)).max() < 80


def test_a_field_is_coloured_as_matplotlib_colours_it():
    from matplotlib import colormaps

    rng = np.random.default_rng(7)
    values = rng.random((40, 50))
    values[0, :6] = [0.0, 1.0, 1 - 1e-12, 0.5, -3.0, 7.0]  # the ends, just below 1, outside [0, 1]
    for dtype in (np.float64, np.float32):
        v = values.astype(dtype)
        ref = (colormaps["inferno"](np.clip(v, 0, 1))[..., :3] * 255).astype(np.uint8)
        assert np.array_equal(render.colour_mapped(v, "inferno"), ref)


def test_a_chart_of_large_p_risk_keeps_its_axis_label_inside_the_picture():
    import io

    from PIL import Image

    png = render.pareto_png([(i, 40.0 + 3 * i, 123456.0 - 9000 * i) for i in range(8)], [0, 1],
                            {"astar": (40.0, 123456.0), "oracle": (61.0, 60000.0)}, title="a -> b")
    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"))
    assert (img[:, :3] > 250).all()  # the picture's left edge is blank: the label and the ticks are not cut
    assert (img[:, 3:40] < 128).any()  # ... and the y axis's label is there
