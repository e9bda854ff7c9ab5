"""Independent reference implementations shared by the tests (importable as ``helpers``)."""
