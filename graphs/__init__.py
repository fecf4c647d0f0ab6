"""The sample graphs, their media and the sample rigs, shipped as package data (`facegraph init DIR` copies them)."""
