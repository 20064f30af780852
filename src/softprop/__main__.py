from softprop.cli import main

main()
