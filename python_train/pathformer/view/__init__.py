"""pathformer-view: the operator's browser page (live 3D scene, daemon status, signed commands)."""
