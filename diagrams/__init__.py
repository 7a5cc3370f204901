"""Builders that wire the project's systems into Drake Diagrams, scenario runners and the CLI
(``python -m diagrams --help``)."""
