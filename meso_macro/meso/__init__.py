"""meso subpackage."""
