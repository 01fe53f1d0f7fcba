"""``pslc explain``: why did an atom get its value? Each ground rule, hard constraint and
bound that touches it, with its pull at the optimum; the pulls satisfy stationarity."""

from pslc.explain.core import (
                               Contribution,
                               ExplainError,
                               Explanation,
                               OtherAtom,
                               atom_var,
                               explain,
                               explain_many,
                               explain_var,
                               object_atoms,
                               parse_atom,
                               potential_factors,
                               related_atoms,
                               stationarity,
)

__all__ = ["Contribution", "ExplainError", "Explanation", "OtherAtom", "atom_var", "explain", "explain_many", "explain_var",
           "object_atoms", "parse_atom", "potential_factors", "related_atoms", "stationarity"]
