"""sarl: segmented active reward learning (a replication of the MSc thesis).

See docs/design.md for the layers and the contracts between modules.
"""
