"""Source terms beside the bed: friction, rain and infiltration (``specs``: what a scene asks
for; ``terms``: the kernel code)."""
