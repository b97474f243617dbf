"""Commands that reproduce the paper's figures."""
