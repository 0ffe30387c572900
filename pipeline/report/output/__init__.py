"""Output: drawing the figures in worker processes, the HTML (jinja2 templates) and the PDF."""
