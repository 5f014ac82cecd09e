"""panav.config: options merged from the command line, the environment and the config file."""
from __future__ import annotations

import pytest

from panav.config import load_profiles, merge, resolve
from panav.errors import DataFormatError
from panav.pipeline import PlanOptions
from panav.selection import VLMOptions


def test_merge_keeps_the_defaults_of_values_not_given():
    o = merge(PlanOptions(), k=None, overlap=0.5)
    assert o.k == PlanOptions.k and o.overlap == 0.5
    with pytest.raises(TypeError):
        merge(PlanOptions(), no_such_field=1)


def test_command_line_beats_environment_beats_file(tmp_path, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[vlm]\nmodel = "file"\nvotes = 7\nbase_url = "http://127.0.0.1:1/v1"\n')
    monkeypatch.delenv("PANAV_VLM_MODEL", raising=False)
    monkeypatch.delenv("PANAV_VLM_BASE_URL", raising=False)
    assert resolve({}, config_file=cfg) == {"model": "file", "votes": 7, "base_url": "http://127.0.0.1:1/v1"}
    monkeypatch.setenv("PANAV_VLM_MODEL", "env")
    assert resolve({"votes": None}, config_file=cfg)["model"] == "env"
    assert resolve({"model": "cli", "votes": 2}, config_file=cfg) | {} == {"model": "cli", "votes": 2,
                                                                         "base_url": "http://127.0.0.1:1/v1"}


def test_settings_become_vlm_options_by_their_config_keys():
    o = VLMOptions.from_settings({"model": "m", "timeout": 9, "prompt": "x.txt", "retries": 0}, name="p")
    assert (o.model, o.timeout_s, o.prompt_file, o.retries, o.name) == ("m", 9, "x.txt", 0, "p")
    assert o.votes == VLMOptions.votes  # not given: the default


def test_a_profile_refuses_keys_and_values_in_place_of_names(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[vlm.a]\nmodel = "m"\napi_key = "sk-1"\n')
    with pytest.raises(DataFormatError, match="API keys are not read from files"):
        load_profiles(cfg)
    cfg.write_text('[vlm.a]\nmodel = "m"\napi_key_env = "sk-not a name"\n')
    with pytest.raises(DataFormatError, match="must name an environment variable"):
        load_profiles(cfg)
    cfg.write_text('[vlm.a]\nmodel = "m"\napi_key_env = "MY_KEY"\nmax_concurrency = 2\n')
    assert load_profiles(cfg) == {"a": {"model": "m", "api_key_env": "MY_KEY", "max_concurrency": 2}}
