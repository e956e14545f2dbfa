"""Foundations every stage uses: typed configs, statistics, small utilities, code hashes for reruns.

Imports nothing from the rest of ``afa`` (``afa.io`` beside it is the other foundation: the files stages
pass between them).
"""
