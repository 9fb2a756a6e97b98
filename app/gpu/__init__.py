"""GPU side: GL contexts, GPU resources and render passes (main thread only)."""
