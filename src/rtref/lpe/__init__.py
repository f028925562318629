"""Light path expressions: which classes of light paths a render computes.

``grammar`` parses an expression, ``dfa`` compiles it to a minimal DFA (the language
and its semantics are documented there), ``filter`` runs the DFA inside the kernels,
``classes`` decides which classes a scene and an integrator produce, and ``compare``
renders per-class comparisons. This module is the API the rest of rtref imports.
"""

from rtref.lpe.dfa import DFA, LPE, compile_ast, compile_lpe, intersect_empty, join_table
from rtref.lpe.grammar import (
    ALPHABET,
    D_,
    E_,
    G_,
    L_,
    S_,
    SYMBOL,
    LPEError,
    parse,
    reverse_ast,
    to_python_regex,
)

__all__ = ["ALPHABET", "D_", "DFA", "E_", "G_", "LPE", "LPEError", "L_", "SYMBOL", "S_",
           "compile_ast", "compile_lpe", "intersect_empty", "join_table", "parse",
           "reverse_ast", "to_python_regex"]
