"""The tiled 2-D grid that the SAR sums and the log-odds map both store in."""
