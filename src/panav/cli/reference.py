"""The CLI reference (Markdown), generated from the commands themselves: every command, argument and option
with its help text. The docs site's "CLI reference" page is this text (``docs/hooks.py``)."""
from __future__ import annotations


def _rows(cmd) -> list[str]:
    lines = []
    for p in cmd.params:
        if getattr(p, "hidden", False) or p.name == "help":
            continue
        if p.param_type_name == "argument":
            name = f"`{(p.metavar or p.name).upper()}`"
        else:
            name = ", ".join(f"`{o}`" for o in [*p.opts, *p.secondary_opts])
        text = (getattr(p, "help", None) or "").replace("|", "\\|").replace("\n", " ")
        default = getattr(p, "default", None)
        if getattr(p, "required", False):
            text += " (required)"
        elif default not in (None, False, (), "") and "default" not in text:
            text += f" (default {default})"
        lines.append(f"| {name} | {text} |")
    return lines


def markdown() -> str:
    """The reference of every command (loads every command module)."""
    from . import command_tree

    root = command_tree()
    out = ["# CLI reference", "", "Generated from the commands (`panav COMMAND --help` prints the same).", "",
           "Root options: " + ", ".join(f"`{o}`" for p in root.params for o in p.opts if o.startswith("--")) + ".",
           ""]

    def walk(cmd, path):
        subs = getattr(cmd, "commands", None)
        if subs:
            for name in sorted(subs) if path else list(subs):
                walk(subs[name], [*path, name])
            return
        out.extend([f"## `panav {' '.join(path)}`", "", (cmd.help or "").strip(), "", "| argument / option | |",
                    "|---|---|", *_rows(cmd), ""])

    walk(root, [])
    return "\n".join(out) + "\n"
