"""What every assembly holds: the fields (with the pair coefficients ``c_k``, ``K`` of them),
the pair scheme, the stage update and the order."""
from ..runtime.fields import SceneValue



class Assembly:
    """The common part of the assemblies (``window.py``, ``particle.py``)."""

    in_place = False        # whether a stage may update the state in place
    count = SceneValue()    # particles in use

    def __init__(self, fields, scheme, update, reach, order):
        self.scene = self.fields = fields
        self.scheme, self.update = scheme, update
        self.real = fields.real
        self.K = int(reach)             # neighbour offsets; their c_k are fields.coefficients
        self.order = order
