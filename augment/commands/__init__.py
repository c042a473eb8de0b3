"""Command handlers: one function per ``augment`` subcommand, called by ``cli.py`` with one frozen
options object (``options*.py``). They load inputs, call the stages and print; the stages never
import them."""
