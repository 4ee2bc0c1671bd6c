"""Small fixed-size linear algebra for kernels (ti.func), and reading and writing vectors and
matrices packed into the rows of 2-D arrays (the per-body and per-segment tables)."""
import taichi as ti


@ti.func
def vec3_at(a: ti.template(), row, col):
    return ti.Vector([a[row, col], a[row, col + 1], a[row, col + 2]])


@ti.func
def quat_at(a: ti.template(), row, col):
    return ti.Vector([a[row, col], a[row, col + 1], a[row, col + 2], a[row, col + 3]])


@ti.func
def mat3_at(a: ti.template(), row, col):
    """The 3x3 matrix stored row-major from column col."""
    return ti.Matrix([[a[row, col + 3 * r + k] for k in ti.static(range(3))]
                      for r in ti.static(range(3))])


@ti.func
def put_at(a: ti.template(), row, col, v: ti.template(), n: ti.template()):
    for k in ti.static(range(n)):
        a[row, col + k] = v[k]


@ti.func
def put_mat3_at(a: ti.template(), row, col, m):
    for r in ti.static(range(3)):
        for k in ti.static(range(3)):
            a[row, col + 3 * r + k] = m[r, k]


@ti.func
def skew(v):
    """[v]x: skew(v) @ u = v x u."""
    return ti.Matrix([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@ti.func
def block6(top_left, top_right, bottom_left, bottom_right):
    """The 6x6 matrix of four 3x3 blocks."""
    out = ti.Matrix.zero(float, 6, 6)
    for r in ti.static(range(3)):
        for k in ti.static(range(3)):
            out[r, k] = top_left[r, k]
            out[r, k + 3] = top_right[r, k]
            out[r + 3, k] = bottom_left[r, k]
            out[r + 3, k + 3] = bottom_right[r, k]
    return out


@ti.func
def cholesky6(A):
    """The lower Cholesky factor L (A = L L^T) of a symmetric positive definite 6x6 A."""
    L = ti.Matrix.zero(float, 6, 6)
    for i in ti.static(range(6)):
        for j in ti.static(range(i + 1)):
            acc = A[i, j]
            for k in ti.static(range(j)):
                acc -= L[i, k] * L[j, k]
            if ti.static(i == j):
                L[i, i] = ti.sqrt(ti.max(acc, 1e-30))
            else:
                L[i, j] = acc / L[j, j]
    return L


@ti.func
def cholesky_back6(L, B, cols: ti.template()):
    """A^-1 B for A = L L^T (cholesky6) and a 6 x cols B."""
    X = B
    for c in ti.static(range(cols)):
        for i in ti.static(range(6)):
            acc = X[i, c]
            for k in ti.static(range(i)):
                acc -= L[i, k] * X[k, c]
            X[i, c] = acc / L[i, i]
        for i in ti.static(range(5, -1, -1)):
            acc = X[i, c]
            for k in ti.static(range(i + 1, 6)):
                acc -= L[k, i] * X[k, c]
            X[i, c] = acc / L[i, i]
    return X


@ti.func
def cholesky_solve6(A, B, cols: ti.template()):
    """A^-1 B for a symmetric positive definite 6x6 A and a 6 x cols B (unrolled)."""
    return cholesky_back6(cholesky6(A), B, cols)
