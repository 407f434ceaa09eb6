#!/usr/bin/env python3
"""Writes tests/data/pit_stone.ply: a concave test stone, a block with a deep
square pit, as a scanner might leave it (millimetres, far from the origin).

Outer block 160 x 160 x 80 mm, pit 80 x 80 mm and 60 mm deep (its floor
20 mm above the block's bottom), built from 20 mm voxels so that every face
is exact. Volume 1 664 000 mm^3, 0.8125 of its convex hull's.
The block's bottom centre lies at OFFSET (mm).

    python3 scripts/pit-stone.py > tests/data/pit_stone.ply
"""

CELL = 20
N = (8, 8, 4)
OFFSET = (12_500, -3_000, 400)


def filled(i, j, k):
    if not (0 <= i < N[0] and 0 <= j < N[1] and 0 <= k < N[2]):
        return False
    return k == 0 or not (2 <= i < 6 and 2 <= j < 6)


def main():
    index, vertices, faces = {}, [], []

    def vertex(c):
        p = tuple(c[a] * CELL + OFFSET[a] - (N[a] * CELL // 2 if a < 2 else 0) for a in range(3))
        if p not in index:
            index[p] = len(vertices)
            vertices.append(p)
        return index[p]

    for i in range(N[0]):
        for j in range(N[1]):
            for k in range(N[2]):
                if not filled(i, j, k):
                    continue
                for axis in range(3):
                    for side in (0, 1):
                        nb = [i, j, k]
                        nb[axis] += 2 * side - 1
                        if filled(*nb):
                            continue
                        u, w = (axis + 1) % 3, (axis + 2) % 3

                        def corner(du, dw):
                            c = [i, j, k]
                            c[axis] += side
                            c[u] += du
                            c[w] += dw
                            return vertex(c)

                        if side == 1:
                            q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                        else:
                            q = [corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)]
                        faces.append(q)  # a quad, as many scanners' tools write them
    print("ply\nformat ascii 1.0\ncomment drystack test stone: a block with a deep pit, mm")
    print(f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z")
    print(f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header")
    for v in vertices:
        print(*v)
    for f in faces:
        print(len(f), *f)


main()
