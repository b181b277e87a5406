"""FMI access: one FMU extracted once and instantiated once per process (`fmu`), the FMUs'
failure categories in words (`failures`), and the evaluation of designs on an FMU, serial, in
a process pool or on Dask (`evaluate`)."""
