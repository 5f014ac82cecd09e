"""The messages a newcomer meets say what to do (issue 32)."""
from __future__ import annotations


def test_a_misspelt_rooms_auto_is_named(small_dataset, tmp_path, cli):
    code, _, err = cli("build", small_dataset["ply"], "--rooms", "atuo", "-o", tmp_path / "M")
    assert code == 2 and "no such rooms file: atuo" in err and "--rooms auto" in err
    code, _, err = cli("build", small_dataset["ply"], "--rooms", tmp_path / "rooms.yaml", "-o", tmp_path / "M")
    assert code == 2 and "no such rooms file" in err and "did you mean" not in err


def test_the_robot_map_s_image_for_its_yaml_is_named(small_mapdir, tmp_path, cli):
    import numpy as np
    from PIL import Image

    Image.fromarray(np.full((20, 20), 254, np.uint8)).save(tmp_path / "map.pgm")
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    code, _, err = cli("align", small_mapdir, "--to", tmp_path / "map.pgm")
    assert code == 2 and "is the map's image; give its YAML" in err and str(tmp_path / "map.yaml") in err
