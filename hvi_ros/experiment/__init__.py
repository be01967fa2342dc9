"""The paper's experiment: identify, compensate, compare (Table 1)."""
