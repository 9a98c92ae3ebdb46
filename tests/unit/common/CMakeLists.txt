# common tests
