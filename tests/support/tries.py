"""Trie helpers of the ray tests."""


def root_path(trie, node):
    """Offsets from the root to ``node`` following ``parent`` (the node's root path), for any
    trie with ``d_row``, ``d_col`` and ``parent`` arrays."""
    path = []
    while node >= 0:
        path.append((int(trie.d_row[node]), int(trie.d_col[node])))
        node = int(trie.parent[node])
    return path[::-1]
