"""The identifiers the generated languages reserve, which no model name may take, and who reserves each.

`check` refuses them (P203, naming who needs the word), so that every target can be generated from
any model that checks.  The built-in targets' languages are here rather than in their modules so that
checking a model does not import the code generators; a target registered at run time claims its
own words when it registers (`pogc.targets.registry.register`), and they are refused from then on.
"""

from __future__ import annotations

import keyword

PYTHON = frozenset(keyword.kwlist)
C = frozenset("""auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary NAN INFINITY main errno""".split()) | frozenset(
    # the macros of the headers the generated C includes (math, stdlib, stdio, float, stddef, errno, and
    # glibc's M_ constants): a parameter named `NULL` or `HUGE_VAL` would be replaced before compiling (#47)
    """HUGE_VAL HUGE_VALF HUGE_VALL FP_INFINITE FP_NAN FP_NORMAL FP_SUBNORMAL FP_ZERO FP_FAST_FMA FP_FAST_FMAF
FP_FAST_FMAL FP_ILOGB0 FP_ILOGBNAN MATH_ERRNO MATH_ERREXCEPT math_errhandling fpclassify isfinite isinf isnan
isnormal signbit isgreater isgreaterequal isless islessequal islessgreater isunordered M_E M_LOG2E M_LOG10E M_LN2
M_LN10 M_PI M_PI_2 M_PI_4 M_1_PI M_2_PI M_2_SQRTPI M_SQRT2 M_SQRT1_2 EXIT_FAILURE EXIT_SUCCESS MB_CUR_MAX NULL
RAND_MAX BUFSIZ EOF FILENAME_MAX FOPEN_MAX L_tmpnam SEEK_CUR SEEK_END SEEK_SET TMP_MAX _IOFBF _IOLBF _IONBF stderr
stdin stdout FLT_RADIX FLT_ROUNDS FLT_EVAL_METHOD DECIMAL_DIG FLT_DIG DBL_DIG LDBL_DIG FLT_MANT_DIG DBL_MANT_DIG
LDBL_MANT_DIG FLT_EPSILON DBL_EPSILON LDBL_EPSILON FLT_MAX DBL_MAX LDBL_MAX FLT_MIN DBL_MIN LDBL_MIN FLT_MAX_EXP
DBL_MAX_EXP LDBL_MAX_EXP FLT_MIN_EXP DBL_MIN_EXP LDBL_MIN_EXP FLT_MAX_10_EXP DBL_MAX_10_EXP LDBL_MAX_10_EXP
FLT_MIN_10_EXP DBL_MIN_10_EXP LDBL_MIN_10_EXP offsetof EDOM ERANGE EILSEQ fmi2True fmi2False""".split())
# MATLAB's keywords (`iskeyword`), and the Simulink build script's own variables (they live in the base
# workspace beside the parameters)
MATLAB = frozenset("""break case catch classdef continue else elseif end enumeration events for function global
if methods otherwise parfor persistent properties return spmd switch try while sys pogc_ports""".split())
# Scilab's keywords: parameters become variables of the Xcos diagram's context.
SCILAB = frozenset("""abort break case catch continue do else elseif end endfunction for function if resume
return select then try while""".split())


def _who(language: str) -> str:
    return f"the generated {language} code"


# By target, in the order of the built-in targets: the first to claim a word is the one a message names.
_CLAIMS: dict[str, tuple[str, frozenset[str]]] = {
    "python": (_who("Python"), PYTHON), "c": (_who("C"), C), "fmu": (_who("C"), C),
    "simulink": (_who("MATLAB"), MATLAB), "xcos": (_who("Scilab"), SCILAB),
}


def claim(target: str, language: str, words: frozenset[str]) -> None:
    """Target `target` generates `language` (a name for messages), in which `words` are reserved."""
    _CLAIMS[target] = (_who(language), frozenset(words))


def release(target: str) -> None:
    _CLAIMS.pop(target, None)


def reserved_names() -> dict[str, str]:
    """Every reserved word, with who reserves it (for `check`'s message)."""
    found: dict[str, str] = {}
    for who, words in _CLAIMS.values():
        for word in sorted(words):
            found.setdefault(word, who)
    return found


def fresh_name(stem: str, taken: set[str], first: int = 2) -> str:
    """`stem`, or `stem_2`, `stem_3`, ... (from `first`): the first not in `taken`, which it joins.  How every
    writer of names pogc makes (a lowered network's blocks, a diagram's, a realised model's) keeps them apart."""
    chosen, count = stem, first - 1
    while chosen in taken:
        count += 1
        chosen = f"{stem}_{count}"
    taken.add(chosen)
    return chosen
