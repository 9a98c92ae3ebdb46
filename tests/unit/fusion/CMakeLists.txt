# fusion tests
