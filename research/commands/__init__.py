"""CLI subcommands: each module has ``register(subparsers)`` that adds its parser and sets
``func(args) -> int`` as the handler. :mod:`research.cli` lists the modules."""
