"""The pilot side: scripted pilots now, the terminal console later (issue 5)."""
