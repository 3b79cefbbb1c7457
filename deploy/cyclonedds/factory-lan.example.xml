<?xml version="1.0" encoding="UTF-8"?>
<!--
  deflash: EXAMPLE Cyclone DDS 0.10 configuration for a grinding cell whose processes run on several hosts
  of a factory LAN. Copy it per site (e.g. to /etc/deflash/cyclonedds.xml), replace every SITE: value,
  and select it with CYCLONEDDS_URI=file:///etc/deflash/cyclonedds.xml. See README.md in this folder.

  What a site must decide and provide:
    - the one production NIC of each host (name below; the same name on all hosts keeps one file);
    - the cell's domain id (one per cell, so that cells on one LAN never see each other's jobs);
    - discovery: either the unicast Peers list of the cell's hosts (default below, works on any switch), or
      multicast on the production NIC only (alternative below; needs IGMP snooping on the switches);
    - net.core.rmem_max / wmem_max of at least 4 MiB on every host (sysctl), or the socket buffers below
      are silently smaller and large clouds slower;
    - DDS Security (on, section at the end): the site of `deploy/security init`, in /etc/deflash/dds-security.

  The large-sample tuning is that of loopback.xml (see the comments there for the why); what differs on a
  real network is noted where it matters.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <!-- SITE: the cell's domain id; processes then use DDS_DOMAIN_DEFAULT. 0..231 are valid with the
       participant indices below (7400 + 250*domain + 11 + 2*63 must stay below 65536). -->
  <Domain Id="7">
    <General>
      <!-- SITE: the production NIC, by name. Only this interface is used: no traffic on office, camera or
           maintenance networks, and a host whose NIC is missing refuses to start (presence_required)
           rather than silently picking another one. -->
      <Interfaces>
        <NetworkInterface name="prod0" presence_required="true"/>
      </Interfaces>

      <!-- Discovery by the unicast Peers list below; no multicast anywhere. -->
      <AllowMulticast>false</AllowMulticast>
      <!-- ALTERNATIVE, multicast on the production NIC only (it is the only interface configured): new
           hosts need no Peers entry. Use "spdp" to multicast only participant discovery and keep data
           unicast, or "true" to let data to several readers go out once. Needs IGMP snooping, or the
           multicast floods every port of the switch.
      <AllowMulticast>spdp</AllowMulticast>
      -->

      <!-- Large samples, as in loopback.xml. On a 1500-byte MTU each 65500 B datagram is split into ~45 IP
           fragments and losing one loses the datagram (the 62 KiB fragment is resent as a whole): fine on a
           dedicated, switched production LAN; on a lossy one, or without jumbo frames, consider
           FragmentSize 8 KiB (MTU 9000) or 1344 B (Cyclone's default, no IP fragmentation). -->
      <MaxMessageSize>65500B</MaxMessageSize>
      <MaxRexmitMessageSize>65500B</MaxRexmitMessageSize>
      <FragmentSize>62KiB</FragmentSize>
    </General>

    <Discovery>
      <!-- SITE: every host of the cell (hostnames must resolve when a process starts; IP addresses avoid
           the DNS dependency). Each process sends its announcements to the discovery ports of indices
           0..MaxAutoParticipantIndex of each peer. The list must include the host itself (one file for all
           hosts does): with a Peers list, 0.10 does not add the own address (it only does so when there
           is neither a list nor multicast), and processes on one host would not find each other. -->
      <Peers>
        <Peer Address="cell7-ipc.plant.example"/>      <!-- registration, segmentation, pathfit -->
        <Peer Address="cell7-scanner.plant.example"/>  <!-- acquisition -->
        <Peer Address="cell7-robot.plant.example"/>    <!-- robot gateway -->
        <Peer Address="mes-gateway.plant.example"/>    <!-- MES: job requests -->
      </Peers>
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Up to ~40 processes per host (5 services x 4 instances + clients + recorder); must stay <= 119. -->
      <MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>
      <!-- A stage instance that dies (power, kill) holds up the reliable writers that send to it until its
           lease runs out; 5 s (default 10 s) keeps that below the 5 s a large write may block, and is long
           enough that a busy LAN does not drop live servers. -->
      <LeaseDuration>5s</LeaseDuration>
      <!-- Optional defence against a mis-set domain id on a shared LAN: participants only discover peers
           with the same tag.
      <Tag>cell7</Tag>
      -->
    </Discovery>

    <Internal>
      <!-- SITE: raise net.core.rmem_max/wmem_max to the "max" here on every host. "min" stays "default":
           a min above the kernel limit makes Cyclone refuse to start. -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
      <SocketSendBufferSize min="default" max="4MiB"/>
      <!-- Keep WhcHigh below what a receiving host's socket buffer holds (about twice rmem_max, in 64 KB
           datagrams), divided by the number of cloud writers sending to one process at once. -->
      <Watermarks>
        <WhcLow>1KiB</WhcLow>
        <WhcHigh>4MiB</WhcHigh>
        <WhcHighInit>4MiB</WhcHighInit>
        <WhcAdaptive>true</WhcAdaptive>
      </Watermarks>
    </Internal>

    <!--
      DDS Security (OMG DDS-Security 1.1, docs/security.md), ON: discovery, liveliness and every topic's data
      encrypted, per-role permissions. The site is made by `deploy/security init` (site DIR) and copied,
      without its private/ folder, to /etc/deflash/dds-security on every host; each process joins as one of
      its identities (identities/<name>/: a service's own name, deflashctl for the MES client, recorder).
      deflash's own processes take the site from DEFLASH_SECURITY (set it in /etc/deflash/deflash.env:
      DEFLASH_SECURITY=/etc/deflash/dds-security), check its files at startup (an expired or revoked
      certificate is refused naming the file and the date) and set the same files as participant QoS,
      which overrides this section. This section serves tools that only read the XML (ddsperf, a site's
      own programs): they join as ${DEFLASH_IDENTITY}. All participants of the domain must use security,
      or they do not see each other: a process without an identity discovers nothing.
      The plugins are Debian's (package libddsc0debian, /usr/lib/x86_64-linux-gnu/libddsc0debian/), found
      by their short names. The documents cover domain ids 0..230.
    -->
    <Security>
      <Authentication>
        <Library path="dds_security_auth" initFunction="init_authentication" finalizeFunction="finalize_authentication"/>
        <IdentityCA>file:/etc/deflash/dds-security/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:/etc/deflash/dds-security/identities/${DEFLASH_IDENTITY}/cert.pem</IdentityCertificate>
        <PrivateKey>file:/etc/deflash/dds-security/identities/${DEFLASH_IDENTITY}/key.pem</PrivateKey>
        <!-- Revoked identities (deploy/security revoke); read when a participant is created. -->
        <CRL>file:/etc/deflash/dds-security/crl.pem</CRL>
      </Authentication>
      <AccessControl>
        <Library path="dds_security_ac" initFunction="init_access_control" finalizeFunction="finalize_access_control"/>
        <PermissionsCA>file:/etc/deflash/dds-security/permissions_ca.pem</PermissionsCA>
        <Governance>file:/etc/deflash/dds-security/governance.p7s</Governance>
        <Permissions>file:/etc/deflash/dds-security/identities/${DEFLASH_IDENTITY}/permissions.p7s</Permissions>
      </AccessControl>
      <Cryptographic>
        <Library path="dds_security_crypto" initFunction="init_crypto" finalizeFunction="finalize_crypto"/>
      </Cryptographic>
    </Security>
  </Domain>
</CycloneDDS>
