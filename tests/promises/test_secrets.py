"""Promise: no secret is printed or stored. Credentials in a base URL and keys where a variable's name belongs
are refused before any work, and never echoed (issue 21, items 7, 8, 20)."""
from __future__ import annotations

import pytest

from panav.cli import main

PASSWORD = "s3cr3t-PASSWORD"
TOKEN = "ghp_" + "A1b2C3d4E5f6G7h8I9j0K1l2M3n4O5p6Q7r8"


def plan(capsys, mapdir, out, *extra):
    code = main(["plan", str(mapdir), "--start", "office_1", "--goal", "WC_1", "-o", str(out), *extra])
    cap = capsys.readouterr()
    return code, cap.out + cap.err


@pytest.mark.parametrize("selector", ["vlm", "shortest"])
def test_a_base_url_without_a_scheme_is_refused_and_its_password_never_shown(small_mapdir, tmp_path, capsys, selector):
    url = f"user:{PASSWORD}@127.0.0.1:18000/v1"
    code, text = plan(capsys, small_mapdir, tmp_path / "p", "--selector", selector, "--vlm-model", "m",
                      "--vlm-base-url", url)
    assert code == 2 and "scheme" in text and PASSWORD not in text
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize("url", ["http://127.0.0.1:99999/v1", "http://127.0.0.1:abc/v1", "http://[::1", "ftp://x/v1",
                                 "http:///v1"])
def test_a_base_url_that_cannot_be_reached_in_form_exits_2_before_any_work(small_mapdir, tmp_path, capsys, url):
    code, text = plan(capsys, small_mapdir, tmp_path / "p", "--selector", "vlm", "--vlm-model", "m",
                      "--vlm-base-url", url)
    assert code == 2 and "internal error" not in text and not (tmp_path / "p").exists()


def test_a_token_in_place_of_a_variable_name_is_refused_and_never_echoed(small_mapdir, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[vlm.gpt]\nmodel = "m"\nbase_url = "http://127.0.0.1:1/v1"\napi_key_env = "{TOKEN}"\n')
    code, text = plan(capsys, small_mapdir, tmp_path / "p", "--selector", "vlm:gpt", "--config", str(cfg))
    assert code == 2 and TOKEN not in text and "api_key_env" in text
    eps = tmp_path / "e.json"
    eps.write_text('{"episodes": [{"area": "%s", "start": "office_1", "goal": "WC_1"}]}' % small_mapdir)
    code = main(["evaluate", "--episodes", str(eps), "-o", str(tmp_path / "ev"), "--selectors", "vlm:gpt",
                 "--config", str(cfg)])
    cap = capsys.readouterr()
    assert code == 2 and TOKEN not in cap.out + cap.err


def test_plain_variable_names_are_fine():
    from panav.config import looks_like_a_key

    assert not any(looks_like_a_key(n) for n in ("OPENAI_API_KEY", "PANAV_API_KEY", "MY_VLM_KEY_2", "AZURE_OPENAI_KEY"))
    assert all(looks_like_a_key(n) for n in (TOKEN, "sk-proj-abc", "xoxb-123", "AKIAIOSFODNN7EXAMPLE",
                                               "a8f5f167f44f4964e6c998dee827110c3b9e"))
