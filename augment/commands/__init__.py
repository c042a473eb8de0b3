"""Command handlers: one function per ``augment`` subcommand, called by ``cli.py`` with the parsed
arguments. They load inputs, call the stages and print; the stages never import them."""
