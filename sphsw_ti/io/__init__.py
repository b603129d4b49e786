"""Input and output: case files, named problems, measured profiles and results files."""
