"""The quarter car of Zhu & Liang: first-order averaging (averaging.py)."""
