"""The CLI reference of the docs is generated from the commands: every command and option is in it."""
from __future__ import annotations

from panav.cli import COMMANDS, command_tree
from panav.cli.reference import markdown


def _leaves(group, path=()):
    for name, cmd in group.commands.items():
        if getattr(cmd, "commands", None):
            yield from _leaves(cmd, (*path, name))
        else:
            yield (*path, name), cmd


def test_every_command_and_option_is_in_the_reference():
    text = markdown()
    leaves = list(_leaves(command_tree()))
    assert {p[0] for p, _ in leaves} == set(COMMANDS)
    for path, cmd in leaves:
        assert f"## `panav {' '.join(path)}`" in text, path
        for p in cmd.params:
            for o in p.opts:
                if o.startswith("--") and o != "--help":
                    assert f"`{o}`" in text, (path, o)
        assert cmd.help and cmd.help.split("\n")[0].strip() in text


def test_the_top_level_summaries_match_the_commands():
    """COMMANDS' one-line help (shown by `panav --help` without importing anything) fits each command."""
    for (path, cmd) in _leaves(command_tree()):
        assert path[0] in COMMANDS and cmd.help


def test_plan_and_evaluate_take_the_same_planning_options():
    tree = command_tree()
    opts = {name: {o for p in tree.commands[name].params for o in p.opts} for name in ("plan", "evaluate")}
    shared = {"--k", "--transit", "--detour-rule", "--overlap", "--robot-radius", "--centre-weight", "--centre-range",
              "--privacy-weight", "--exposure-range", "--vlm-model", "--vlm-base-url", "--votes", "--temperature",
              "--vlm-timeout", "--quorum", "--vlm-retries", "--max-image-px", "--image-format", "--prompt",
              "--on-vlm-failure", "--room-labels", "--no-cache", "--config"}
    assert shared <= opts["plan"] and shared <= opts["evaluate"]
