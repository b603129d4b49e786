"""What every assembly holds: the fields, the pair scheme, the stage update, the pair
coefficients ``c_k`` (``K`` of them) and the order."""


class Assembly:
    """The common part of the assemblies (``window.py``, ``particle.py``)."""

    in_place = False        # whether a stage may update the state in place

    def __init__(self, fields, scheme, update, coefficients, order):
        self.fields, self.scheme, self.update = fields, scheme, update
        self.real = fields.real
        self.coeffs = tuple(coefficients)
        self.K = len(self.coeffs)
        self.order = order
