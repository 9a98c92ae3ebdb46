# Several hosts: network-namespace lab (deploy/lab.sh).
