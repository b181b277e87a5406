"""FMI access: one FMU extracted once and instantiated once per process (`fmu`), the FMUs'
failure categories in words (`failures`), the evaluation of designs on an FMU (`evaluate`)
and where a batch of them runs: this process, a process pool or Dask (`backends`)."""
