"""The paper's experiments and the closed-loop walk, each a function returning results."""
