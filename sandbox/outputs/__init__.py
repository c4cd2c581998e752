"""What a run leaves behind: plots, videos, comparisons and generated documentation."""
