r"""The lanes version of a function body: ``ctc_forward`` on :data:`LANES` cases at once, each lane bit for bit.

:func:`lanes_function` turns the scalar body of ``ctc_forward(q, v, u, acc)``
(:mod:`ctc.engines.dynamics_writer.aba`, lines of :class:`~ctc.engines.dynamics_writer.algebra.Code`)
into ``ctc_forward_lanes(q, v, u, acc)``, whose arrays are lane-interleaved: entry i of lane l is at
``[i * LANES + l]`` (q: nq·LANES doubles, v, u, acc: nv·LANES; any address a double may have). Every
temporary ``const double tN`` becomes a GCC/Clang vector of LANES doubles (``ctc_v4``), every input
entry ``q[i]`` one vector ``q_i`` loaded once, every output one vector stored (through ``ctc_v4u``, a
vector type aligned as a double: unaligned arrays are fine). The expressions are kept as written, token
for token: the same operations in the same order, on vectors; a constant stays a scalar (vector–scalar
arithmetic broadcasts it: the same IEEE operation in each lane), a negation ``(-x)`` a negation.
``cos`` / ``sin`` of a joint angle are taken lane by lane by the same libm functions (``ctc_sincos4``:
both in one loop, which the compiler makes one ``sincos`` call a lane, as it does in the scalar code).
So, with the file's flags (no fast-math, no FMA contraction: ``-ffp-contract=off`` of
:data:`ctc.engines.dynamics_writer.library.CFLAGS`), lane l of a call is bit for bit ``ctc_forward`` on
lane l's case, whatever instruction set the vectors are compiled to.

The scalar lines have one form (:mod:`ctc.engines.dynamics_writer.algebra`): ``const double tN = E;``
or ``acc[k] = E;`` with E made of temporaries, ``q[i]``, ``v[i]``, ``u[i]``, literal constants (Python's
repr, negative ones parenthesised), ``+ - * /``, parentheses, and the lines ``tN = cos(q[i])`` /
``tN = sin(q[i])``. Each line is tokenized whole against that grammar: a token outside it raises
:class:`ValueError` (a writer change the lanes do not know), never C that computes something else.

On x86-64 with GCC or Clang and glibc the function is compiled twice, for AVX2 and for the baseline
(SSE2), by ``target_clones``: the dynamic loader picks the one the machine runs, so a library in a cache
shared by machines never runs an instruction its machine lacks (``-DCTC_LANES_TARGETS=`` compiles the
baseline alone); elsewhere once, for the baseline. Measured here (gcc 12, -O2, a C driver compiled with the
file's flags, CPU time per case of 4-case calls against one call a case, median of 15 interleaved rounds of
1 024 states; /tmp script, not kept): the two-link arm 0.81× (AVX2 or baseline alike: its 4 ``sincos``
calls dominate), the Panda 0.32× (0.60× baseline). AVX2 is worth its second copy: the build's extra time
is in :mod:`ctc.engines.dynamics_writer.writer`.
"""

from __future__ import annotations

import re

__all__ = ["LANES", "LANES_FUNCTION", "lanes_function"]

#: Cases per call of ``ctc_forward_lanes``.
LANES = 4
#: The lanes function's name.
LANES_FUNCTION = "ctc_forward_lanes"

#: The vector types (``ctc_v4``; ``ctc_v4u``: one at any double's address, for loads and stores), the
#: instruction-set choice, and the lane-by-lane libm helpers (by pointer: no vector crosses a call's ABI).
_PRELUDE = (
    f"typedef double ctc_v4 __attribute__((vector_size({8 * LANES})));",
    f"typedef double ctc_v4u __attribute__((vector_size({8 * LANES}), aligned(8), may_alias));",
    "#ifndef CTC_LANES_TARGETS",
    "#if defined(__x86_64__) && defined(__GLIBC__) && defined(__has_attribute)",
    "#if __has_attribute(target_clones)",
    '#define CTC_LANES_TARGETS __attribute__((target_clones("avx2", "default")))',
    "#endif",
    "#endif",
    "#endif",
    "#ifndef CTC_LANES_TARGETS",
    "#define CTC_LANES_TARGETS",
    "#endif",
)
#: The lane-by-lane libm helpers, by what they take (written only when called).
_HELPERS = {
    "sincos": (
        "static inline void ctc_sincos4(const ctc_v4* x, ctc_v4* c, ctc_v4* s) {",
        f"  for (int l = 0; l < {LANES}; l++) {{ (*c)[l] = cos((*x)[l]); (*s)[l] = sin((*x)[l]); }}",
        "}",
    ),
    "cos": (
        "static inline void ctc_cos4(const ctc_v4* x, ctc_v4* c) {",
        f"  for (int l = 0; l < {LANES}; l++) (*c)[l] = cos((*x)[l]);",
        "}",
    ),
    "sin": (
        "static inline void ctc_sin4(const ctc_v4* x, ctc_v4* s) {",
        f"  for (int l = 0; l < {LANES}; l++) (*s)[l] = sin((*x)[l]);",
        "}",
    ),
}

_TEMPORARY = re.compile(r"  const double (t\d+) = (.+);")
_OUTPUT = re.compile(r"  acc\[(\d+)\] = (.+);")
_TRIG = re.compile(r"(cos|sin)\(q\[(\d+)\]\)")
#: One token of an expression: blanks, a parenthesis, an operator, a constant, a temporary, an input entry.
_TOKEN = re.compile(
    r"(?P<blank> +)|(?P<paren>[()])|(?P<op>[-+*/])|(?P<number>\d+(?:\.\d*)?(?:e[-+]?\d+)?)"
    r"|(?P<temp>t\d+)\b|(?P<input>[quv])\[(?P<index>\d+)\]"
)
#: A variable of a lanes expression: a temporary or a loaded input.
_VARIABLE = re.compile(r"\b(?:t\d+|[quv]_\d+)\b")


def lanes_function(forward: list[str]) -> list[str]:
    """The file's lines of ``ctc_forward_lanes``: the vector types and helpers, the function, a blank line.

    Args:
        forward: the body of ``ctc_forward`` (its lines, as :func:`ctc.engines.dynamics_writer.writer.function_bodies`).

    Raises:
        ValueError: a line outside the grammar of the module docstring (named).
    """
    state = _Lanes(_trig_pairs(forward))
    body = [out for line in forward for out in state.line(line)]
    loads = [
        f"  const ctc_v4 {name} = *(const ctc_v4u*)({name[0]} + {LANES * int(name[2:])});"
        for name in sorted(state.inputs, key=_order)
    ]
    helpers = [line for kind in ("sincos", "cos", "sin") if kind in state.called for line in _HELPERS[kind]]
    signature = (
        f"CTC_LANES_TARGETS void {LANES_FUNCTION}(const double* q, const double* v, const double* u, double* acc) {{"
    )
    return [*_PRELUDE, *helpers, signature, *loads, *body, "}", ""]


def _order(name: str) -> tuple[str, int]:
    """Inputs in the order q, u, v, then by index."""
    return name[0], int(name[2:])


def _trig_pairs(forward: list[str]) -> dict[str, tuple[str, str]]:
    """Each cosine and sine temporary of one angle taken both ways, to (cosine, sine) (the first of each)."""
    first: dict[tuple[str, str], str] = {}
    for line in forward:
        if (m := _TEMPORARY.fullmatch(line)) and (trig := _TRIG.fullmatch(m[2])):
            first.setdefault((trig[1], trig[2]), m[1])
    pairs: dict[str, tuple[str, str]] = {}
    for (kind, angle), name in first.items():
        if kind == "cos" and ("sin", angle) in first:
            pairs[name] = pairs[first["sin", angle]] = (name, first["sin", angle])
    return pairs


class _Lanes:
    """The lanes lines of one body, written line by line: the inputs they read and the helpers they call."""

    def __init__(self, pairs: dict[str, tuple[str, str]]) -> None:
        self.pairs = pairs
        self.inputs: dict[str, None] = {}  # the input entries read, as their vectors' names (once each)
        self.called: set[str] = set()  # the helpers called: "sincos", "cos", "sin"
        self._done: set[str] = set()  # the temporaries of pairs written

    def line(self, line: str) -> list[str]:
        """One scalar line as lanes lines (a cosine and sine pair at the first of the two, none at the other)."""
        if m := _TEMPORARY.fullmatch(line):
            name, value = m[1], m[2]
            trig = _TRIG.fullmatch(value)
            if trig is None:
                return [f"  const ctc_v4 {name} = {_vector(self._expression(value, line))};"]
            angle = f"q_{trig[2]}"
            self.inputs[angle] = None
            if name in self._done:
                return []  # written with its partner
            if name in self.pairs:
                c, s = self.pairs[name]
                self._done.update((c, s))
                self.called.add("sincos")
                return [f"  ctc_v4 {c}, {s};", f"  ctc_sincos4(&{angle}, &{c}, &{s});"]
            self.called.add(trig[1])
            return [f"  ctc_v4 {name};", f"  ctc_{trig[1]}4(&{angle}, &{name});"]
        if m := _OUTPUT.fullmatch(line):
            return [f"  *(ctc_v4u*)(acc + {LANES * int(m[1])}) = {_vector(self._expression(m[2], line))};"]
        raise ValueError(f"lanes: a line of ctc_forward that is neither a temporary nor an output: {line!r}")

    def _expression(self, value: str, line: str) -> str:
        """An expression with each input entry ``q[i]`` as its loaded vector ``q_i``; every other token kept."""
        out, at = [], 0
        while at < len(value):
            m = _TOKEN.match(value, at)
            if m is None:
                raise ValueError(
                    f"lanes: {value[at:]!r} of the line {line!r} is not in the grammar of ctc_forward's lines"
                )
            if m["input"]:
                name = f"{m['input']}_{m['index']}"
                self.inputs[name] = None
                out.append(name)
            else:
                out.append(m[0])
            at = m.end()
        return "".join(out)


def _vector(value: str) -> str:
    """A lanes expression as a vector: one that reads no variable (a constant) is the same in every lane."""
    if _VARIABLE.search(value):
        return value
    return "(ctc_v4){" + ", ".join([value] * LANES) + "}"
