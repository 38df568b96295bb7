"""The paper's protocol and what is written from it: Table 5 over the graph or in
process, the studies and tuning grids, the findings and their claims as data, the
rendered reports (docs/results.md, the README's headline) and their figures.

Imports: every layer above it (the engine, graph runs through ``runtime``, bags through
``offline``, the node programs of ``fmfc_ros.nodes.programs``).
"""
