"""``.. cli-reference::``: the command-line reference, generated from the CLI's argparse parser.

The parser is the one ``python -m diagrams`` runs (``diagrams.cli._parser()``), so every
subcommand, option, default and help text on the page is the CLI's own. Per subcommand: its
description, the usage line, a table of its options and the scenario class it runs (linked to
the scenario reference).
"""
from __future__ import annotations

import argparse
import sys

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles


def subcommands(parser: argparse.ArgumentParser) -> dict:
    """``{name: (subparser, one-line help)}`` of the parser's subcommands, in the parser's order."""
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {a.dest: a.help for a in action._choices_actions}
    return {name: (sub, sub.description or helps.get(name) or "") for name, sub in action.choices.items()}


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _flags(action) -> str:
    if not action.option_strings:
        return f"``{action.dest}``"
    metavar = "" if action.nargs == 0 else f" {action.metavar or action.dest.upper()}"
    return ", ".join(f"``{s}{metavar}``" for s in action.option_strings)


def command_rst(name: str, sub: argparse.ArgumentParser, description: str, scenario: str | None) -> list:
    title = f"``{name}``"
    lines = [f".. _cli-{name}:", "", title, "-" * len(title), "", _cell(description), ""]
    if scenario:
        lines += [f"Scenario: :ref:`{scenario} <scenario-{scenario}>` (``python -m diagrams scenario {name}`` "
                  "prints its defaults as YAML).", ""]
    lines += [".. code-block:: text", "", "   " + " ".join(sub.format_usage().split()), ""]
    rows = [a for a in sub._actions if not isinstance(a, argparse._HelpAction)]
    lines += [".. list-table::", "   :header-rows: 1", "   :widths: 30 70", "", "   * - option", "     - meaning"]
    for a in rows:
        help_text = _cell(a.help or "")
        if a.choices is not None and not isinstance(a, argparse._SubParsersAction):
            help_text += f" (one of: {', '.join(map(str, a.choices))})"
        if a.required:
            help_text += " (required)"
        lines += [f"   * - {_flags(a)}", f"     - {help_text}"]
    return lines + [""]


class CliReference(SphinxDirective):
    has_content = False

    def run(self):
        from diagrams import cli

        parser = cli._parser()
        for c in cli.COMMANDS:   # rebuild this page when the CLI or a scenario module changes
            self.env.note_dependency(sys.modules[c.scenario.__module__].__file__)
        self.env.note_dependency(cli.__file__)
        scenarios = {c.name: c.scenario.__name__ for c in cli.COMMANDS}
        lines = [parser.description or "", "", ".. code-block:: text", "",
                 "   " + " ".join(parser.format_usage().split()), ""]
        subs = subcommands(parser)
        lines += [".. list-table::", "   :header-rows: 1", "", "   * - command", "     - what it does"]
        for name, (sub, description) in subs.items():
            lines += [f"   * - :ref:`{name} <cli-{name}>`", f"     - {_cell(description)}"]
        lines.append("")
        for name, (sub, description) in subs.items():
            lines += command_rst(name, sub, description, scenarios.get(name))
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="cli-reference"), container)
        return container.children


def setup(app):
    app.add_directive("cli-reference", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
