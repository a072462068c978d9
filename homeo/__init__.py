"""homeo — guided self-organisation for robot learning.

The maths room: the learning rules in numpy (`homeo.homeokinetic`, ...), their CasADi
derivations (`homeo.symbolic`), and the FMU generator and builder. `homeo` never imports `sim`.
"""

__version__ = "0.1.0"
