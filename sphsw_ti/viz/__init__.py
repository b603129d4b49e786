"""Pictures: frames (GGUI or matplotlib), the live view, plots and movies."""
