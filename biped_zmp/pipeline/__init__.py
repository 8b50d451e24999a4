"""The commands that run the analyses and experiments end to end and write their results."""
