"""PathFormer: lattice trajectory generation with a constraint-masked causal Transformer."""

__version__ = "0.1.0"
