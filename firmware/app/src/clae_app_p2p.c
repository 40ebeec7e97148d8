/* CLAE steering app: neighbour states over the Crazyflie's peer-to-peer radio broadcast.
 *
 * Packet (P2P port CLAE_P2P_PORT, 28 bytes, little endian): magic 0xC1, version 1, sender
 * id (low byte of the radio address), the sender's formation group (param clae.group; the
 * formation head's teammates are the neighbours of the robot's own group), position
 * x y z and velocity x y z as float32 (world frame, m and m/s). The radio-task callback
 * only queues valid packets; the app task moves them into the neighbour table, stamped
 * with the local receive time, so stale neighbours age out there. */
#include <string.h>

#include "FreeRTOS.h"
#include "clae_app.h"
#include "radiolink.h"
#include "task.h"

#define CLAE_P2P_PORT 0x0A
#define CLAE_P2P_MAGIC 0xC1
#define CLAE_P2P_VERSION 1
#define CLAE_P2P_INBOX 16

typedef struct __attribute__((packed)) {
  uint8_t magic;
  uint8_t version;
  uint8_t id;
  uint8_t group;
  float pos[3];
  float vel[3];
} clae_p2p_state_t;

typedef struct {
  float pos[3];
  float vel[3];
  uint32_t stamp_ms;
  uint8_t id;
  uint8_t group;
} clae_p2p_entry_t;

static clae_p2p_entry_t inbox[CLAE_P2P_INBOX];
static uint32_t inbox_count; /* entries queued (capped: the oldest are overwritten) */
static uint32_t inbox_head;
static uint8_t own;
static P2PPacket outgoing;

static void received(P2PPacket *packet) {
  clae_p2p_state_t msg;
  if (packet->port != CLAE_P2P_PORT || packet->size != sizeof msg) {
    return;
  }
  memcpy(&msg, packet->data, sizeof msg);
  if (msg.magic != CLAE_P2P_MAGIC || msg.version != CLAE_P2P_VERSION || msg.id == own) {
    return;
  }
  const uint32_t now = T2M(xTaskGetTickCount());
  taskENTER_CRITICAL();
  clae_p2p_entry_t *slot = &inbox[(inbox_head + inbox_count) % CLAE_P2P_INBOX];
  memcpy(slot->pos, msg.pos, sizeof slot->pos);
  memcpy(slot->vel, msg.vel, sizeof slot->vel);
  slot->stamp_ms = now;
  slot->id = msg.id;
  slot->group = msg.group;
  if (inbox_count < CLAE_P2P_INBOX) {
    inbox_count++;
  } else {
    inbox_head = (inbox_head + 1) % CLAE_P2P_INBOX;
  }
  taskEXIT_CRITICAL();
}

void clae_app_p2p_init(uint8_t own_id) {
  own = own_id;
  p2pRegisterCB(received);
}

void clae_app_p2p_broadcast(uint8_t group, const float pos[3], const float vel[3]) {
  clae_p2p_state_t msg = {CLAE_P2P_MAGIC, CLAE_P2P_VERSION, own, group, {0}, {0}};
  memcpy(msg.pos, pos, sizeof msg.pos);
  memcpy(msg.vel, vel, sizeof msg.vel);
  outgoing.port = CLAE_P2P_PORT;
  outgoing.size = sizeof msg;
  memcpy(outgoing.data, &msg, sizeof msg);
  radiolinkSendP2PPacketBroadcast(&outgoing);
}

void clae_app_p2p_drain(clae_neighbor_table_t *table) {
  clae_p2p_entry_t batch[CLAE_P2P_INBOX];
  uint32_t n;
  taskENTER_CRITICAL();
  n = inbox_count;
  for (uint32_t i = 0; i < n; ++i) {
    batch[i] = inbox[(inbox_head + i) % CLAE_P2P_INBOX];
  }
  inbox_count = 0;
  inbox_head = 0;
  taskEXIT_CRITICAL();
  for (uint32_t i = 0; i < n; ++i) {
    /* non-finite states are refused by the table */
    clae_neighbors_update(table, batch[i].id, batch[i].group, batch[i].pos, batch[i].vel,
                          batch[i].stamp_ms);
  }
}
