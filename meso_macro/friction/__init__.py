"""friction subpackage."""
