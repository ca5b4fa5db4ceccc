"""The command-line programs, one module per console script, and what they share."""
