"""The promises, checked by mutation: valid files of every kind panav reads, mutated, run through the CLI.

:func:`seeds` makes one small valid input of each kind (a two-room floor as PCD in its three encodings, PLY, LAS,
E57, OBJ, GLB, a robot's map.yaml with its PGM and its PNG, a rooms file, an episodes file, a VLM's reply).
:data:`mutation` (a hypothesis strategy) draws edits of one file: bytes flipped, inserted, deleted, duplicated, the
file cut short, a number of its header made huge, negative, NaN or empty. :class:`Worker` runs each case in a
child process under a memory and a time limit (``_fuzz_worker.py``), and :func:`check` asserts the promise:

- exit 0 with panav's complete output, or exit 2 (3 for no route) with one ``error:`` line (and a hint);
- never exit 1, never an exception past ``main()``, never out of memory or past the time limit;
- nothing of the user's touched: the inputs, a file of the user's beside the output, no leftover beside it.
"""
from __future__ import annotations

import io
import json
import os
import re
import struct
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

memory_limit_bytes = 1024 ** 3  # [bytes] a case may map this much beyond the worker's imports
case_timeout_s = 20  # [s] one case: a small input never takes longer
NASTY = ["0", "-1", "1e12", "2147483648", "9223372036854775808", "nan", "inf", "-inf", "1e300", "3e9", "", "x",
         "0.5", "1e-300", "99999999999999999999"]


def tiny_floor() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two 4 x 4 m rooms joined by a 0.9 m door, floor, walls and ceiling sampled every 5 cm:
    xyz float64 (N, 3) [m], rgb uint8 (N, 3), intensity float32 (N,)."""
    s, h = 0.05, 2.6
    gx, gy = np.meshgrid(np.arange(0, 8, s), np.arange(0, 4, s))
    floor = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    ceiling = floor + [0, 0, h]
    z = np.arange(0, h, s)

    def wall(x0, y0, x1, y1):
        n = int(max(abs(x1 - x0), abs(y1 - y0)) / s) + 1
        t = np.linspace(0, 1, n)
        xy = np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)])
        return np.column_stack([np.repeat(xy, len(z), axis=0), np.tile(z, len(xy))])

    walls = [wall(0, 0, 8, 0), wall(0, 4, 8, 4), wall(0, 0, 0, 4), wall(8, 0, 8, 4),
             wall(4, 0, 4, 1.55), wall(4, 2.45, 4, 4)]
    xyz = np.concatenate([floor, ceiling, *walls])
    rng = np.random.default_rng(0)
    xyz = xyz + rng.normal(0, 0.003, xyz.shape)
    rgb = np.where(xyz[:, 2:3] < 0.02, [180, 170, 150], [230, 230, 225]).astype(np.uint8)
    return xyz, rgb, rgb.mean(axis=1).astype(np.float32)


def _pcd(xyz, inten, data: str) -> bytes:
    n = len(xyz)
    head = (f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
            f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n").encode()
    cols = [xyz[:, 0], xyz[:, 1], xyz[:, 2], inten]
    if data == "ascii":
        return head + "".join(f"{a:.4f} {b:.4f} {c:.4f} {d:.1f}\n" for a, b, c, d in zip(*cols)).encode()
    if data == "binary":
        return head + np.column_stack(cols).astype("<f4").tobytes()
    import lzf

    raw = b"".join(np.asarray(c, "<f4").tobytes() for c in cols)  # fields one after another
    comp = lzf.compress(raw)
    return head + struct.pack("<II", len(comp), len(raw)) + comp


def _ply(xyz, rgb) -> bytes:
    rec = np.empty(len(xyz), [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"),
                              ("blue", "u1")])
    rec["x"], rec["y"], rec["z"] = xyz.T
    rec["red"], rec["green"], rec["blue"] = rgb.T
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(rec)}\nproperty float x\nproperty float y\n"
            "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n").encode()
    return head + rec.tobytes()


def _las(xyz, inten, tmp: Path) -> bytes:
    import laspy

    hdr = laspy.LasHeader(point_format=2, version="1.2")
    hdr.scales = [0.001] * 3
    hdr.offsets = [0.0] * 3
    las = laspy.LasData(hdr)
    las.x, las.y, las.z = xyz.T
    las.intensity = inten.astype(np.uint16)
    buf = io.BytesIO()
    las.write(buf)
    return buf.getvalue()


def _e57(xyz, tmp: Path) -> bytes:
    import pye57

    p = tmp / "seed.e57"
    e = pye57.E57(str(p), mode="w")
    e.write_scan_raw({"cartesianX": xyz[:, 0], "cartesianY": xyz[:, 1], "cartesianZ": xyz[:, 2]})
    e.close()
    return p.read_bytes()


def _mesh():
    """Two rooms and a door as a trimesh (boxes: floor, ceiling, walls)."""
    import trimesh

    def box(size, centre):
        return trimesh.creation.box(size, trimesh.transformations.translation_matrix(centre))

    parts = [box((8, 4, 0.02), (4, 2, -0.01)), box((8, 4, 0.02), (4, 2, 2.61)),
             box((8, 0.1, 2.6), (4, 0, 1.3)), box((8, 0.1, 2.6), (4, 4, 1.3)), box((0.1, 4, 2.6), (0, 2, 1.3)),
             box((0.1, 4, 2.6), (8, 2, 1.3)), box((0.1, 1.55, 2.6), (4, 0.775, 1.3)),
             box((0.1, 1.55, 2.6), (4, 3.225, 1.3))]
    return trimesh.util.concatenate(parts)


def _map_images() -> tuple[bytes, bytes, bytes]:
    """A robot's map of the two rooms at 5 cm: (map.yaml, map.pgm, map.png)."""
    from PIL import Image

    img = np.full((100, 180), 205, np.uint8)
    img[10:90, 10:170] = 254
    img[10:90, [10, 169]] = 0
    img[[10, 89], 10:170] = 0
    img[10:40, 89:91] = 0
    img[58:90, 89:91] = 0
    out = []
    for fmt in ("PPM", "PNG"):
        b = io.BytesIO()
        Image.fromarray(img).save(b, format=fmt)
        out.append(b.getvalue())
    yaml = b"image: map.pgm\nmode: trinary\nresolution: 0.05\norigin: [-0.5, -0.5, 0.0]\nnegate: 0\n" \
           b"occupied_thresh: 0.65\nfree_thresh: 0.25\n"
    return yaml, out[0], out[1]


@dataclass
class Case:
    """One input: its files (name -> bytes), which one is mutated, the command (``{in}``: the input folder,
    ``{out}``: the output folder), the exit codes allowed besides 0 and 2, the output's kind."""

    files: dict[str, bytes]
    target: str
    args: list[str]
    kind: str
    allowed: tuple[int, ...] = (0, 2)
    vlm: bool = False
    extra: dict = field(default_factory=dict)


def seeds(tmp: Path, mapdir: Path) -> dict[str, Case]:
    """The valid inputs, by kind. ``mapdir``: a map bundle (the episodes' area, the VLM case's map)."""
    xyz, rgb, inten = tiny_floor()
    build = ["build", "{in}/%s", "--rooms", "auto", "-o", "{out}", "--resolution", "0.05"]
    mesh = _mesh()
    obj = mesh.export(file_type="obj").encode() if isinstance(mesh.export(file_type="obj"), str) else \
        mesh.export(file_type="obj")
    glb = mesh.export(file_type="glb")
    yaml, pgm, png = _map_images()
    rooms = (b"rooms:\n- name: office_1\n  type: office\n  polygon: [[0, 0], [4, 0], [4, 4], [0, 4]]\n"
             b"- name: office_2\n  type: office\n  polygon: [[4, 0], [8, 0], [8, 4], [4, 4]]\n")
    eps = json.dumps({"episodes": [{"area": str(mapdir), "start": "office_1", "goal": "WC_1",
                                    "instruction": "send medicine"}]}).encode()
    reply = json.dumps({"observation": "two routes", "reasoning": "quiet", "path_id": 0}).encode()
    c = {
        "pcd_ascii": Case({"s.pcd": _pcd(xyz[::4], inten[::4], "ascii")}, "s.pcd", [*build[:1], "{in}/s.pcd",
                                                                                      *build[2:]], "map bundle"),
        "pcd_binary": Case({"s.pcd": _pcd(xyz, inten, "binary")}, "s.pcd", [build[0], "{in}/s.pcd", *build[2:]],
                           "map bundle"),
        "pcd_compressed": Case({"s.pcd": _pcd(xyz, inten, "binary_compressed")}, "s.pcd",
                               [build[0], "{in}/s.pcd", *build[2:]], "map bundle"),
        "ply": Case({"s.ply": _ply(xyz, rgb)}, "s.ply", [build[0], "{in}/s.ply", *build[2:]], "map bundle"),
        "las": Case({"s.las": _las(xyz, inten, tmp)}, "s.las", [build[0], "{in}/s.las", *build[2:]], "map bundle"),
        "e57": Case({"s.e57": _e57(xyz, tmp)}, "s.e57", [build[0], "{in}/s.e57", *build[2:]], "map bundle"),
        "obj": Case({"m.obj": obj}, "m.obj", [build[0], "{in}/m.obj", *build[2:]],
                    "map bundle"),
        "glb": Case({"m.glb": glb}, "m.glb", [build[0], "{in}/m.glb", *build[2:]],
                    "map bundle"),
        "map_yaml": Case({"map.yaml": yaml, "map.pgm": pgm}, "map.yaml", ["build", "{in}/map.yaml", "-o", "{out}"],
                         "map bundle"),
        "map_pgm": Case({"map.yaml": yaml, "map.pgm": pgm}, "map.pgm", ["build", "{in}/map.yaml", "-o", "{out}"],
                        "map bundle"),
        "map_png": Case({"map.yaml": yaml.replace(b"map.pgm", b"map.png"), "map.png": png}, "map.png",
                        ["build", "{in}/map.yaml", "-o", "{out}"], "map bundle"),
        "rooms_yaml": Case({"s.ply": _ply(xyz, rgb), "rooms.yaml": rooms}, "rooms.yaml",
                           ["build", "{in}/s.ply", "--rooms", "{in}/rooms.yaml", "-o", "{out}"], "map bundle"),
        "episodes": Case({"e.json": eps}, "e.json", ["evaluate", "--episodes", "{in}/e.json", "-o", "{out}",
                                                      "--selectors", "shortest,privacy"], "evaluation", (0, 2, 3)),
        "vlm_reply": Case({"reply.txt": reply}, "reply.txt",
                          ["plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "-o", "{out}",
                           "--selector", "vlm", "--vlm-model", "m", "--vlm-retries", "0", "--votes", "3",
                           "--on-vlm-failure", "privacy", "--vlm-base-url", "{vlm}"], "plan", vlm=True),
    }
    return c


_NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][+-]?\d+)?")


def mutate(data: bytes, ops: list[tuple]) -> bytes:
    """``data`` with the edits ``ops`` applied, in order (see :data:`mutation`)."""
    b = bytearray(data)
    for op in ops:
        kind = op[0]
        at = min(len(b), int(op[1] * len(b))) if b else 0
        if kind == "flip" and b:
            b[min(at, len(b) - 1)] = op[2]
        elif kind == "insert":
            b[at:at] = op[2]
        elif kind == "delete":
            del b[at:at + op[2]]
        elif kind == "dup":
            b[at:at] = b[at:at + op[2]]
        elif kind == "truncate":
            del b[at:]
        elif kind == "number":  # a number of the head (a header, a YAML value) made nasty
            nums = list(_NUMBER.finditer(bytes(b[:4096])))
            if nums:
                m = nums[op[2] % len(nums)]
                b[m.start():m.end()] = op[3].encode()
    return bytes(b)


mutation = st.lists(st.one_of(
    st.tuples(st.just("flip"), st.floats(0, 1), st.integers(0, 255)),
    st.tuples(st.just("insert"), st.floats(0, 1), st.binary(min_size=1, max_size=16)),
    st.tuples(st.just("delete"), st.floats(0, 1), st.integers(1, 64)),
    st.tuples(st.just("dup"), st.floats(0, 1), st.integers(1, 4096)),
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("number"), st.just(0.0), st.integers(0, 200), st.sampled_from(NASTY)),
), min_size=1, max_size=3)


class Worker:
    """A child process running cases (``_fuzz_worker.py``), restarted when a case kills it."""

    def __init__(self, env: dict):
        self.env = env
        self.proc = None
        self.sent = 0

    def _start(self) -> None:
        script = Path(__file__).with_name("_fuzz_worker.py")
        self.proc = subprocess.Popen([sys.executable, str(script), str(memory_limit_bytes)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=self.env,
                                     cwd=self.env.get("PANAV_FUZZ_CWD"))
        line = self.proc.stdout.readline()
        assert line and json.loads(line).get("ready"), "the fuzz worker did not start"

    def run(self, args: list[str], timeout_s: float = case_timeout_s) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        self.sent += 1
        self.proc.stdin.write(json.dumps({"id": self.sent, "args": args, "timeout_s": timeout_s}) + "\n")
        self.proc.stdin.flush()
        import select

        ready, _, _ = select.select([self.proc.stdout], [], [], timeout_s + 30)
        line = self.proc.stdout.readline() if ready else ""
        if not line:  # killed (a crash, a hang past the alarm): the promise is broken
            self.proc.kill()
            self.proc.wait()
            code = self.proc.returncode
            self.proc = None
            return {"code": None, "err": f"the worker died ({code}) or hung", "seconds": timeout_s, "timeout": True}
        r = json.loads(line)
        if r.get("id") != self.sent:  # an answer to an earlier case (this one's caller was interrupted): start afresh
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            return self.run(args, timeout_s)
        return r

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def check(case: Case, data: bytes, worker: Worker, root: Path, *, vlm_url: str | None = None) -> dict:
    """Run ``case`` with its target replaced by ``data`` under ``root`` and assert the promise; returns the
    outcome."""
    inp, user, out = root / "in", root / "user", root / "out"
    inp.mkdir(parents=True)
    user.mkdir()
    (user / "notes.txt").write_text("the user's notes")
    files = dict(case.files)
    files[case.target] = data
    for name, b in files.items():
        (inp / name).write_bytes(b)
    before = _tree(inp)
    args = [a.replace("{in}", str(inp)).replace("{out}", str(out)).replace("{vlm}", vlm_url or "") for a in case.args]
    r = worker.run(args)
    what = f"panav {' '.join(args)}: exit {r['code']} in {r['seconds']:.1f} s\n{r['err']}"
    assert not r["timeout"], "past the time limit: " + what
    assert r["code"] in case.allowed, what
    text = r["err"]
    for bad in ("internal error", "escaped main()", "ran out of memory", "Traceback"):
        assert bad not in text, what
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("warning:")
             and not ln.startswith("  hint:")]
    if r["code"] == 0:
        assert not lines, what
        marker = json.loads((out / ".panav-output").read_text())
        assert marker["kind"] == case.kind, what
    else:
        assert len(lines) == 1 and lines[0].startswith("error:"), what
        assert not out.exists() or case.kind == "evaluation", what
    assert _tree(inp) == before, "an input was changed: " + what
    assert (user / "notes.txt").read_text() == "the user's notes", what
    left = sorted(p.name for p in root.iterdir() if p.name not in ("in", "user", "out"))
    assert not left, f"left beside the output: {left}; " + what
    return r


def env_for(base: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env.setdefault("PANAV_CACHE_DIR", str(base / "cache"))
    return env
