/* Memory map of the `stages` profiling build only: the whole 4 MiB of each
 * mps2-an500 SSRAM, because that build keeps extra per-stage buffers beside
 * the workspace. Its sizes are not budgets; `budget.x` holds the budget. */
MEMORY
{
  FLASH  : ORIGIN = 0x00000000, LENGTH = 1M
  FRAMES : ORIGIN = 0x00100000, LENGTH = 3M
  RAM    : ORIGIN = 0x20000000, LENGTH = 4M
}

SECTIONS
{
  .goji_frames : ALIGN(4)
  {
    KEEP(*(.goji_frames .goji_frames.*));
  } > FRAMES
} INSERT AFTER .rodata;
