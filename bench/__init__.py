"""Benchmarks and accuracy studies of meso_macro (not part of the installed package).

Run every script as a module from the repository root: ``python -m bench.<script>``;
bench/README.md lists them.
"""
