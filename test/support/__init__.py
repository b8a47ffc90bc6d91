"""Helpers shared by the tests and bench/node_latency.py: node processes and a graph probe.

Imported as ``support`` (``from support.probe import GraphProbe``): pyproject.toml puts
``test/`` on pytest's ``sys.path``; ``test.support`` would be the standard library's.
"""
