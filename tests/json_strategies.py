"""Hypothesis strategies shared by the bad-input tests of the file readers."""
from hypothesis import strategies as st


def json_values(list_size: int, dict_size: int):
    """Any JSON value (nested lists and objects up to the given sizes, 12 leaves at most)."""
    return st.recursive(st.none() | st.booleans() | st.floats() | st.integers()
                        | st.text(max_size=4),
                        lambda inner: st.lists(inner, max_size=list_size)
                        | st.dictionaries(st.text(max_size=6), inner, max_size=dict_size),
                        max_leaves=12)
