"""Time: integrators, step-size control and the stage sequence of one step."""
