"""A faster Taichi frontend: Taichi 1.7 turns a kernel's Python AST into its IR on every
first launch in a process (its offline cache keeps only the compiled code), and for every
AST node it visits it formats a source excerpt (file, line and a ^^^ marker under the
node, through textwrap) for the error messages and the debug info. That formatting was
up to half of a first frame's time (PERFORMANCE.md, "First frame"), because our ti.func
helpers are inlined many times and the same nodes are formatted again and again. The
excerpt depends only on the node's place in its source, so it is memoised by that place.

install() wraps ASTTransformerContext.get_pos_info (Taichi's, unchanged) in that memo; it
does nothing where Taichi's internals are not the ones this was written against, or with
UNIFIED_FRONTEND_CACHE=0 in the environment (benchmarks/bench_first_frame.py compares).
verify=True computes both every time and raises on any difference (tests/test_compiled.py).
"""
import os

_installed = {}


def _place(ctx, node):
    """Everything get_pos_info reads of the node and its context but the source lines
    themselves, which the file, the function's first line and its length stand for."""
    body = getattr(node, "body", None)
    first = body[0].lineno if isinstance(body, list) and body and \
        hasattr(body[0], "lineno") else None
    return (ctx.file, ctx.lineno_offset, ctx.indent, ctx.func.func.__name__,
            type(node).__name__, node.lineno, node.col_offset,
            getattr(node, "end_lineno", None), getattr(node, "end_col_offset", None), first,
            len(ctx.src))


def install(verify=False):
    """Memoise Taichi's per-node source excerpts (idempotent). Returns whether it did."""
    if os.environ.get("UNIFIED_FRONTEND_CACHE") == "0":
        return False
    try:
        from taichi.lang.ast import ast_transformer_utils as utils
        context = utils.ASTTransformerContext
        original = context.get_pos_info
    except (ImportError, AttributeError):
        return False
    if _installed:
        return True
    memo, calls = {}, [0]

    def get_pos_info(self, node):
        calls[0] += 1
        try:
            key = _place(self, node)
        except AttributeError:          # a node without a place: as Taichi does it
            return original(self, node)
        msg = memo.get(key)
        if msg is None:
            msg = memo[key] = original(self, node)
        elif verify:
            fresh = original(self, node)
            if fresh != msg:
                raise AssertionError(f"frontend_cache: a memoised excerpt differs:\n{msg}\n"
                                     f"---\n{fresh}")
        return msg
    context.get_pos_info = get_pos_info
    _installed.update(original=original, memo=memo, calls=calls)
    return True
