"""Path-following laws (eqs. 13-38) and observers (eqs. 19, 30-34); no simulator inside."""
