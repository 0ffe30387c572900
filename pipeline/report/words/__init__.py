"""Words: labels with units, numbers, the findings and captions, the objective in an engineer's
words, and the tables as text."""
